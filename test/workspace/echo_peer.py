"""Second process of the interface round-trip test: echoes every heli_interfaces type back.

Messages on ``/rt/<Type>`` come back on ``/rt/<Type>/echo``; the services answer with fields
derived from the request, so the test sees both directions of each service type.
"""

import sys

from rclpy.node import Node

from heli_interfaces import msg, srv

TYPES = [msg.MotorVoltages, msg.ControllerState, msg.FaultDescription, msg.Fault, msg.FaultState]


class EchoPeer(Node):
    def __init__(self):
        super().__init__('heli_echo_peer')
        self._pubs = []
        for t in TYPES:
            name = t.__name__
            pub = self.create_publisher(t, f'/rt/{name}/echo', 10)
            self._pubs.append(pub)
            self.create_subscription(t, f'/rt/{name}', pub.publish, 10)
        self.create_service(srv.InjectFault, '/rt/inject', self.inject)
        self.create_service(srv.ClearFaults, '/rt/clear', self.clear)
        self.get_logger().info('echo peer ready')

    def inject(self, req, resp):
        f = req.fault
        resp.success = True
        resp.id = len(f.magnitude) * 1000 + f.seed
        resp.message = f'{f.target}/{f.model}/{list(f.magnitude)}/{f.start}/{f.duration}'
        return resp

    def clear(self, req, resp):
        resp.success = True
        resp.cleared = [i + 1 for i in req.ids]
        resp.message = f'cleared {len(req.ids)}'
        return resp


def main() -> int:
    # the nodes' main body (heli_common.runtime.node_main.run_node), not rclpy.spin: rclpy's
    # handler shuts the context down inside the signal, and a spin that had just checked it then
    # fails on a dead context under load (exit 1, the race of issue 14)
    from heli_common.runtime import node_main

    return node_main.run_node(EchoPeer, sys.argv, 'echo peer of the interface round-trip test')


if __name__ == '__main__':
    sys.exit(main())
