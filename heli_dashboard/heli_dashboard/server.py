"""The dashboard's web server: one page, its static files, a WebSocket of live data and the
two fault requests (Tornado, in a thread of its own at normal priority; no rclpy here).

Routes:

* ``GET /``: the page; ``GET /static/...``: its scripts, styles and the vendored uPlot;
* ``GET /ws``: WebSocket; the server sends JSON text (``hello`` once, then ``frame`` at the
  page rate and ``state`` on change), the page sends nothing;
* ``POST /api/inject`` (a fault request, JSON) and ``POST /api/clear`` (``{"ids": [...]}``):
  answered with ``{"ok", "message", "sent", "id"}``.

Safety: every request must name an allowed ``Host`` (the loopback names and the bound address,
with the port: a page of another site reached through DNS rebinding is refused); the WebSocket
and the POSTs must also come from an allowed ``Origin`` (a page of another site open in the same
browser cannot read the stream nor inject a fault), and the POSTs must be ``application/json``.
Refusals are 403 with a one-line reason. Responses forbid framing (no click-jacking) and carry
a content security policy of this origin only.

Back-pressure: while a page's previous message is still being written, only the newest frame
and the newest state wait for it (one of each), so nothing queues up in the server whatever
the browser does.
"""

from __future__ import annotations

import asyncio
import json
import socket
import threading
from concurrent.futures import Future
from pathlib import Path
from typing import Any, Callable, Iterable

import tornado.httpserver
import tornado.ioloop
import tornado.netutil
import tornado.web
import tornado.websocket

__all__ = [
    'WEB_DIR',
    'LOOPBACK_HOSTS',
    'WebServer',
    'allowed_host_names',
    'host_allowed',
    'origin_allowed',
    'is_loopback',
]

WEB_DIR = Path(__file__).resolve().parent / 'web'
LOOPBACK_HOSTS = ('127.0.0.1', 'localhost', '[::1]')
_WILDCARD = ('0.0.0.0', '::', '')


def is_loopback(host: str) -> bool:
    """True if binding ``host`` serves this machine only."""
    return host in ('127.0.0.1', 'localhost', '::1', '[::1]') or host.startswith('127.')


def allowed_host_names(bind: str, extra: Iterable[str] = ()) -> set[str]:
    """Host names (no port) a request may name: loopback, the bound address, ``extra``, and
    for a wildcard bind this machine's name and addresses."""
    names = set(LOOPBACK_HOSTS)
    names.update(h.strip().lower() for h in extra if h.strip())
    if bind not in _WILDCARD:
        names.add(f'[{bind}]' if ':' in bind else bind)
    else:
        for name in {socket.gethostname(), socket.getfqdn()}:
            if name:
                names.add(name.lower())
                try:
                    infos = socket.getaddrinfo(name, None)
                except OSError:
                    infos = []
                for info in infos:
                    addr = info[4][0]
                    names.add(f'[{addr}]' if ':' in addr else addr)
    return {n.lower() for n in names}


def _with_port(names: Iterable[str], port: int) -> set[str]:
    out = {f'{n}:{port}' for n in names}
    if port == 80:
        out.update(names)
    return out


def host_allowed(host_header: str | None, allowed: set[str]) -> bool:
    """``Host`` (``name:port``) is one of ``allowed`` (case-insensitive)."""
    return bool(host_header) and host_header.strip().lower() in allowed


def origin_allowed(origin: str | None, allowed_hosts: set[str]) -> bool:
    """``Origin`` is ``http://`` + an allowed ``name:port`` (a missing or ``null`` origin is
    refused: the requests that need it are the ones a browser always sends it with)."""
    if not origin:
        return False
    origin = origin.strip().lower()
    if not origin.startswith('http://'):
        return False
    return origin[len('http://') :].rstrip('/') in allowed_hosts


class _Base(tornado.web.RequestHandler):
    def initialize(self, app: 'WebServer') -> None:
        self.app = app

    def set_default_headers(self) -> None:
        self.set_header('X-Frame-Options', 'DENY')
        self.set_header('X-Content-Type-Options', 'nosniff')
        self.set_header('Referrer-Policy', 'no-referrer')
        self.set_header('Cache-Control', 'no-store')
        self.set_header(
            'Content-Security-Policy',
            "default-src 'self'; connect-src 'self'; img-src 'self' data:; "
            "style-src 'self'; script-src 'self'; frame-ancestors 'none'; form-action 'none'",
        )

    def refuse(self, reason: str) -> None:
        self.app.refused(f'{self.request.method} {self.request.path}: {reason}')
        self.set_status(403)
        self.set_header('Content-Type', 'text/plain; charset=utf-8')
        self.finish(f'refused: {reason}\n')

    def prepare(self) -> None:
        if not host_allowed(self.request.host, self.app.allowed_hosts):
            self.refuse(f'Host {self.request.host!r} is not one this dashboard serves')


class _Page(_Base):
    def get(self) -> None:
        self.set_header('Content-Type', 'text/html; charset=utf-8')
        self.finish((self.app.web_dir / 'index.html').read_bytes())


class _Static(tornado.web.StaticFileHandler):
    def initialize(self, path: str, app: 'WebServer') -> None:
        super().initialize(path=path)
        self.app = app

    def set_default_headers(self) -> None:
        _Base.set_default_headers(self)  # type: ignore[arg-type]

    def set_extra_headers(self, path: str) -> None:
        self.set_header('Cache-Control', 'no-store')

    def prepare(self) -> None:
        if not host_allowed(self.request.host, self.app.allowed_hosts):
            self.app.refused(f'GET {self.request.path}: Host {self.request.host!r}')
            raise tornado.web.HTTPError(403, reason='Host not served')


class _Post(_Base):
    """A fault request: Host, Origin and JSON checked before the body is read."""

    def prepare(self) -> None:
        super().prepare()
        if self._finished:
            return
        origin = self.request.headers.get('Origin')
        if not origin_allowed(origin, self.app.allowed_hosts):
            self.refuse(f'Origin {origin!r} is not this dashboard (cross-site request)')
            return
        ctype = self.request.headers.get('Content-Type', '')
        if ctype.split(';')[0].strip().lower() != 'application/json':
            self.refuse(f'Content-Type {ctype!r}: application/json expected')

    def body_json(self) -> Any:
        try:
            return json.loads(self.request.body or b'null')
        except (ValueError, UnicodeDecodeError):
            return ...

    def answer(self, result: dict) -> None:
        self.set_status(200 if result.get('ok') else 400)
        self.set_header('Content-Type', 'application/json')
        self.finish(json.dumps(result))

    async def handle(self, call: Callable[[Any], Future | dict]) -> None:
        body = self.body_json()
        if body is ...:
            self.answer({'ok': False, 'sent': False, 'message': 'the request is not JSON'})
            return
        result = call(body)
        if isinstance(result, Future):
            result = await asyncio.wrap_future(result)
        self.answer(result)


class _Inject(_Post):
    async def post(self) -> None:
        await self.handle(self.app.on_inject)


class _Clear(_Post):
    async def post(self) -> None:
        await self.handle(self.app.on_clear)


class _Socket(tornado.websocket.WebSocketHandler):
    def initialize(self, app: 'WebServer') -> None:
        self.app = app
        self.busy = False
        self.pending: dict[str, str] = {}

    def prepare(self) -> None:
        if not host_allowed(self.request.host, self.app.allowed_hosts):
            self.app.refused(f'WebSocket: Host {self.request.host!r}')
            raise tornado.web.HTTPError(403, reason='Host not served')

    def check_origin(self, origin: str) -> bool:
        ok = origin_allowed(origin, self.app.allowed_hosts)
        if not ok:
            self.app.refused(f'WebSocket: Origin {origin!r} is not this dashboard')
        return ok

    def open(self) -> None:
        # small frames at once: with Nagle's algorithm a frame waits for the browser's delayed
        # ACK of the previous one (tens of ms; the page sends nothing that would carry it)
        self.set_nodelay(True)
        self.app.clients.add(self)
        for text in self.app.greeting():
            self.send(text)

    def on_message(self, message) -> None:
        pass  # the page sends nothing; fault requests go through the POSTs

    def on_close(self) -> None:
        self.app.clients.discard(self)

    def send(self, text: str, kind: str = 'frame') -> None:
        """Send now, or keep it as the next of its kind while the previous write is going
        (a newer text of the same kind replaces it: nothing queues up)."""
        if self.busy:
            if self.pending.get(kind) is not None and kind == 'frame':
                self.app.skipped += 1
            self.pending[kind] = text
            return
        try:
            fut = self.write_message(text)
        except tornado.websocket.WebSocketClosedError:
            self.app.clients.discard(self)
            return
        self.busy = True

        def done(f) -> None:
            self.busy = False
            if f.exception() is not None:
                self.app.clients.discard(self)
                return
            for k in ('state', 'frame'):
                nxt = self.pending.pop(k, None)
                if nxt is not None:
                    self.send(nxt, k)
                    return

        fut.add_done_callback(done)


class WebServer:
    """The page's server, run by :meth:`start` in a thread of its own.

    Args:
        host, port: where to listen (bound in :meth:`start`, so a port in use fails there).
        allowed: Host names (without port) requests may name (:func:`allowed_host_names`).
        on_inject, on_clear: called in the server thread with the request's JSON; return the
            answer dict, or a ``concurrent.futures.Future`` of it (set from any thread).
        greeting: the texts a new page gets first (configuration, the latest state).
        on_refused: told of each refused request (one line).
    """

    def __init__(
        self,
        *,
        host: str,
        port: int,
        allowed: set[str],
        on_inject: Callable[[Any], Future | dict],
        on_clear: Callable[[Any], Future | dict],
        greeting: Callable[[], list[str]],
        on_refused: Callable[[str], None] = lambda line: None,
        web_dir: Path = WEB_DIR,
    ) -> None:
        self.host, self.port = host, port
        self.web_dir = web_dir
        self.allowed_names = allowed
        self.allowed_hosts: set[str] = set()
        self.on_inject, self.on_clear, self.greeting = on_inject, on_clear, greeting
        self._on_refused = on_refused
        self.clients: set[_Socket] = set()
        self.skipped = 0  # frames replaced by a newer one before a busy page could take them
        self.refusals = 0
        self._loop: tornado.ioloop.IOLoop | None = None
        self._thread: threading.Thread | None = None
        self._server: tornado.httpserver.HTTPServer | None = None

    def refused(self, line: str) -> None:
        self.refusals += 1
        self._on_refused(line)

    def _app(self) -> tornado.web.Application:
        a = {'app': self}
        return tornado.web.Application(
            [
                (r'/', _Page, a),
                (r'/ws', _Socket, a),
                (r'/api/inject', _Inject, a),
                (r'/api/clear', _Clear, a),
                (r'/static/(.*)', _Static, {'path': str(self.web_dir), 'app': self}),
            ],
            websocket_ping_interval=5,
            websocket_ping_timeout=15,
            compress_response=False,
        )

    def start(self) -> None:
        """Bind (raises OSError with the reason when the port is taken), then serve in the
        thread ``heli_dash_web``."""
        sockets = tornado.netutil.bind_sockets(self.port, self.host or None)
        self.port = sockets[0].getsockname()[1]  # port 0: the one the system chose
        self.allowed_hosts = _with_port(self.allowed_names, self.port)
        ready = threading.Event()

        def run() -> None:
            asyncio.set_event_loop(asyncio.new_event_loop())
            self._loop = tornado.ioloop.IOLoop.current()
            self._server = tornado.httpserver.HTTPServer(self._app(), xheaders=False)
            self._server.add_sockets(sockets)
            ready.set()
            self._loop.start()
            self._loop.close(all_fds=True)

        self._thread = threading.Thread(target=run, name='heli_dash_web', daemon=True)
        self._thread.start()
        ready.wait(10.0)

    def broadcast(self, text: str, kind: str = 'frame') -> None:
        """Send ``text`` to every open page (callable from any thread). ``kind``: ``frame``
        (a page still writing the previous one gets only the newest) or ``state``."""
        loop = self._loop
        if loop is not None and self.clients:
            loop.add_callback(self._send_all, text, kind)

    def _send_all(self, text: str, kind: str) -> None:
        for client in list(self.clients):
            client.send(text, kind)

    def stop(self) -> None:
        """Close the pages' sockets and the server, stop the thread (from any thread)."""
        loop = self._loop
        if loop is None:
            return

        def shutdown() -> None:
            if self._server is not None:
                self._server.stop()
            for client in list(self.clients):
                client.close()
            loop.stop()

        loop.add_callback(shutdown)
        if self._thread is not None:
            self._thread.join(5.0)
        self._loop = None
