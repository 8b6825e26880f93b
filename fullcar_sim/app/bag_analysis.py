"""``fullcar-sim analyze`` and ``compare``: metrics, tables and plots of recorded runs.

The bags are read by :mod:`fullcar_sim.io.bags`; the tables and figures are the
study's (:mod:`fullcar_sim.app.study`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence

from ..core.analysis.handling import handling_info
from ..core.analysis.metrics import compute_metrics, step_info
from ..io.bags import read_run
from ..io.files import atomic_write_text
from ..io.results import write_results
from .study import change_table, plot_cases


def analyze_bag(path: Path, output: Path, params_files: Sequence[Path] = (),
                overrides: Sequence[str] = (), namespace: Optional[str] = None
                ) -> dict[str, float]:
    """Metrics and plots of a recorded run, written like the analysis node's."""
    run = read_run(path, params_files, overrides, namespace)
    config = run.config
    metrics = compute_metrics(run.samples, step_info(config.road), handling_info(config))
    expected = int(round(config.simulator.duration * config.simulator.publish_rate)) + 1
    write_results(Path(output), metrics, run.stamps_ns, run.values, expected, config)
    plot_cases({Path(path).name: run.samples}, Path(path).name, Path(output) / 'plots')
    return metrics


def compare_bags(path_a: Path, path_b: Path, output: Path,
                 overrides: Sequence[str] = (), namespace: Optional[str] = None) -> str:
    """The % change table and overlaid plots of two recorded runs (of the car in
    ``namespace`` in both)."""
    label_a, label_b = Path(path_a).name, Path(path_b).name
    if label_a == label_b:
        label_a, label_b = f'A: {label_a}', f'B: {label_b}'
    run_a = read_run(path_a, (), overrides, namespace)
    run_b = read_run(path_b, (), overrides, namespace)
    metrics_a = compute_metrics(run_a.samples, step_info(run_a.config.road),
                                handling_info(run_a.config))
    metrics_b = compute_metrics(run_b.samples, step_info(run_b.config.road),
                                handling_info(run_b.config))
    table = '\n'.join([f'# {label_b} against {label_a}', ''] +
                      change_table({label_a: metrics_a, label_b: metrics_b})) + '\n'
    atomic_write_text(Path(output) / 'compare.md', table)
    plot_cases({label_a: run_a.samples, label_b: run_b.samples}, 'compare',
               Path(output) / 'plots')
    return table
