"""Test set-up: DDS traffic stays on this machine, one ROS domain per test run;
the ``config`` fixture.

The domain is held by an exclusive lock on a file in the temp directory, so
parallel runs on one machine (two checkouts, CI beside a developer) never
share a domain and never hear each other.
"""

import os
import signal

import pytest

from fullcar_sim.app.runner import claim_domain
from fullcar_sim.core.config.run_config import RunConfig

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

# A run started in the background by a non-interactive shell (`make test &`, a
# CI runner's job) inherits SIGINT ignored, and so would every process a test
# starts: the Ctrl-C tests could not interrupt them.  The tests run with Ctrl-C
# acting, as at a terminal; their children get the default again at exec.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


_DOMAIN, _LOCK = claim_domain()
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


@pytest.fixture
def config():
    """The defaults with these changes: ``config(motor_mass=30.0)`` is that car's
    :class:`~fullcar_sim.core.config.run_config.RunConfig`, validated; a mapping
    of changes may come first (``config(STEP, speed=15.0)``)."""
    def make(*changes, **more):
        values = {}
        for given in changes:
            values.update(given)
        return RunConfig.from_values({**values, **more})
    return make
