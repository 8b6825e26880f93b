#!/usr/bin/env python3
"""The example controller as a second node beside it: torques only.

Started by the runner as an executable with --ros-args and the run's
parameter file; its own ``-p`` overrides after the file's make it answer the
wheel torques (torque vectoring) and not the suspension, which the first node
answers.  For the test of suspension and torque control from two nodes."""

import sys

from fullcar_sim.nodes.ros_common import run_node
from fullcar_sim.nodes.suspension_controller import SuspensionControllerNode

if __name__ == '__main__':
    sys.exit(run_node(SuspensionControllerNode,
                      sys.argv + ['-p', 'controller_law:=none',
                                  '-p', 'controller_torque_law:=torque_vectoring']))
