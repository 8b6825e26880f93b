"""The ``analysis`` node: turns every output sample into the run's metrics.

A :class:`~fullcar_sim.nodes.consumer.ConsumerNode`: it sees every sample, in
order.  When the run ends, or on Ctrl-C, it writes ``metrics.json``,
``metrics.csv`` and ``samples.npz`` atomically into ``output_dir`` and
publishes the metrics on ``/diagnostics``; running values go out every
:data:`RUNNING_EVERY` samples.  A replay (``ros2 bag play``) may end before
the run's last sample: after ``idle_timeout`` seconds without a sample it
writes what it has, marked incomplete, and exits.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

from ..core.config.run_config import RunConfig
from ..io.results import samples_from_table, write_results
from .consumer import ConsumerNode
from .ros_common import flush, run_node, to_time

if TYPE_CHECKING:
    from ..core.analysis.metrics import Samples

#: Running metrics are published every this many samples.
RUNNING_EVERY = 100


def _load_metrics() -> Callable[[Samples, RunConfig], dict[str, float]]:
    """The run's metrics (:func:`~fullcar_sim.core.analysis.metrics.compute_metrics`
    with the parameters' step and handling information) of samples, with all they
    compute with imported: numba (the handling metrics use the kernel's
    functions) and scipy.signal, which the metrics' module imports at its
    first call."""
    import scipy.signal  # noqa: F401

    from ..core.analysis.handling import handling_info
    from ..core.analysis.metrics import compute_metrics, step_info

    def metrics(samples: Samples, config: RunConfig) -> dict[str, float]:
        return compute_metrics(samples, step_info(config.road), handling_info(config))
    return metrics


class AnalysisNode(ConsumerNode):
    """Computes the metrics of the run and writes them."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__('analysis', **node_options)
        self.output_dir = Path(str(self.params['output_dir']))
        self.diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # The metrics load (two seconds and more) once the endpoints are up, so
        # that discovery matches them meanwhile: loaded first, they kept the
        # simulator waiting for this node's discovery after them; loaded at the
        # first running metrics (the 100th sample), they would stall the run.
        self._compute = _load_metrics()
        self.written = False
        self._reported = 0
        self._idle_timeout = float(self.params['idle_timeout'])
        self._last_sample = time.monotonic()
        if self._idle_timeout > 0.0:
            self.create_timer(min(0.5, self._idle_timeout), self._check_idle,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _check_idle(self) -> None:
        silence = time.monotonic() - self._last_sample
        if self.count and silence > self._idle_timeout and not self.done.done():
            self.get_logger().warning(
                f'no sample for {silence:.1f} s (idle_timeout {self._idle_timeout:g} s): '
                f'writing the {self.count} of {self.expected} samples received, marked '
                'incomplete')
            self.finish()
            self.done.set_result(0)

    def on_sample(self, stamp: int) -> None:
        """Publish running metrics and progress; finish after the last sample."""
        self._last_sample = time.monotonic()
        count = self.count
        if count % RUNNING_EVERY == 0:
            self._publish(self.metrics(), final=False)
        percent = 100 * count // self.expected
        if percent // 10 > self._reported // 10:
            self._reported = percent
            self.get_logger().info(f'progress {percent}% ({count} samples)')
        if self.complete and not self.done.done():
            self.finish()
            self.done.set_result(0)

    def metrics(self) -> dict[str, float]:
        """The metrics of the samples received so far."""
        if self.count < 2:
            return {}
        return self._compute(samples_from_table(self.stamps, self.values, self.config),
                             self.config)

    def _publish(self, metrics: dict[str, float], final: bool) -> None:
        status = DiagnosticStatus(
            level=DiagnosticStatus.OK, name=f'{self.get_fully_qualified_name()}: metrics',
            hardware_id='fullcar_sim', message='final' if final else 'running',
            values=[KeyValue(key=k, value=repr(v)) for k, v in metrics.items()]
            + [KeyValue(key='samples', value=str(self.count))])
        array = DiagnosticArray(status=[status])
        array.header.stamp = to_time(int(self.stamps[-1]) if self.count else 0)
        self.diagnostics.publish(array)

    def finish(self) -> None:
        """Write the result files (once) and publish the final metrics."""
        if self.written:
            return
        self.written = True
        metrics = self.metrics()
        write_results(self.output_dir, metrics, self.stamps, self.values, self.expected,
                      self.config)
        self._publish(metrics, final=True)
        flush((self.diagnostics, self.ack))


def main(args: Optional[list[str]] = None) -> int:
    """Run the analysis node until the last sample of the run has arrived."""
    return run_node(AnalysisNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
