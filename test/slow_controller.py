#!/usr/bin/env python3
"""The example suspension controller, slowed down: it sleeps a random 0-20 ms before
each answer, as a controller on a loaded machine might.  For the lockstep tests;
started by the runner as an executable with --ros-args."""

import random
import sys
import time

from fullcar_sim.nodes.ros_common import run_node
from fullcar_sim.nodes.suspension_controller import SuspensionControllerNode


class SlowController(SuspensionControllerNode):
    """Answers late, by a random delay."""

    def answer(self, stamp, parts):
        time.sleep(random.uniform(0.0, 0.02))   # the delay under test, not a wait
        super().answer(stamp, parts)


if __name__ == '__main__':
    sys.exit(run_node(SlowController, sys.argv))
