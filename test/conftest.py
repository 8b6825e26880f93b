"""Test set-up: DDS traffic stays on this machine, one ROS domain per test run.

The domain is held by an exclusive lock on a file in the temp directory, so
parallel runs on one machine (two checkouts, CI beside a developer) never
share a domain and never hear each other.
"""

import fcntl
import os
import signal
import tempfile
from pathlib import Path

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

# A run started in the background by a non-interactive shell (`make test &`, a
# CI runner's job) inherits SIGINT ignored, and so would every process a test
# starts: the Ctrl-C tests could not interrupt them.  The tests run with Ctrl-C
# acting, as at a terminal; their children get the default again at exec.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _claim_domain():
    # Fast DDS on Linux supports domain ids 0..101 (port arithmetic); 0 is
    # left to the user's own ROS graph.
    for domain in range(1, 102):
        handle = open(Path(tempfile.gettempdir()) / f'fullcar_sim_domain_{domain}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return domain, handle
    raise RuntimeError('no free ROS domain id: 101 test runs are already going on')


_DOMAIN, _LOCK = _claim_domain()
os.environ['ROS_DOMAIN_ID'] = str(_DOMAIN)


def pytest_report_header(config):
    return f'ROS_DOMAIN_ID={_DOMAIN} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST'


def pytest_collection_modifyitems(config, items):
    try:
        import rclpy  # noqa: F401
    except ImportError:
        skip = pytest.mark.skip(reason='rclpy is not installed (pip route: make test)')
        for item in items:
            if 'ros' in item.keywords:
                item.add_marker(skip)
