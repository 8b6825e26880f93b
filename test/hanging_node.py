"""A node whose teardown never ends, for the test of ``run_node``'s watchdog: it
is done at once, writes its file in ``finish()``, then hangs in
``destroy_node()``; with ``gil``, in a C call that holds the GIL, as an
extension's blocking call can.

    python hanging_node.py FILE [gil]
"""

import ctypes
import sys
import threading
from pathlib import Path

from rclpy.node import Node
from rclpy.task import Future

from fullcar_sim.nodes.ros_common import declare_schema, run_node


class HangingNode(Node):
    """Done at once; its teardown blocks for ever."""

    def __init__(self) -> None:
        super().__init__('hanging')
        declare_schema(self)
        self.done = Future()
        self.done.set_result(0)

    def finish(self) -> None:
        Path(sys.argv[1]).write_text('finished')

    def destroy_node(self) -> None:
        if sys.argv[2:] == ['gil']:
            ctypes.PyDLL(None).pause()     # a PyDLL call keeps the GIL
        threading.Event().wait()


if __name__ == '__main__':
    sys.exit(run_node(HangingNode, sys.argv[:1]))
