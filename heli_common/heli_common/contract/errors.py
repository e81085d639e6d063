"""Errors shared by the message codecs and converters (no rclpy, no message packages)."""

from __future__ import annotations

__all__ = ['MalformedMessage']


class MalformedMessage(ValueError):
    """A message that cannot be used: wrong names, short arrays, non-finite values, bad CDR."""
