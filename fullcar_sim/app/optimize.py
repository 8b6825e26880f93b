"""``fullcar-sim optimize``: the best trade-offs between comfort and road holding.

NSGA-II from pymoo searches the free parameters' box (see
:func:`fullcar_sim.core.explore.design.check_bounds`).  pymoo, not optuna, because its
problems are evaluated a whole population at a time, which is what the batch
core wants (one batch call per scenario and chunk, vectorised over the designs
and the road seeds), it takes inequality constraints as they are, and a seed
makes a run repeat to the last bit without a study database.

A design is judged on every scenario (a set of overrides) and, on random
roads, on several road seeds: an objective is the mean over all of those runs,
and a constraint holds when it holds on the worst.  Every evaluated design is
kept; after each generation the non-dominated ones among those that meet the
constraints are written (``pareto.csv``, ``pareto.json``), with three picks as
parameter files.  The files of a generation are written together, Ctrl-C
waiting until they are: a stopped search leaves those of its last finished
generation, or none.
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from ..core.analysis.metrics import METRIC_UNITS
from ..core.config.schema import (
    ParameterError,
    Value,
    defaults,
    override_text,
    parse_override,
    validate,
)
from ..core.explore.design import Bound, check_bounds, evaluate
from ..core.sim.integrator import Progress
from ..io.files import atomic_write_json, atomic_write_text, deferred_interrupt, save_figure
from .cluster import Executor, InProcess
from .runner import write_params_file
from .scenarios import SCENARIOS, road_title

#: The objective "road holding": the larger of the axles' dynamic load coefficients.
ROAD_HOLDING = 'road_holding'
#: Objectives besides the metrics, from the metrics.
DERIVED = {ROAD_HOLDING: ('dyn_load_coefficient_front', 'dyn_load_coefficient_rear')}
#: The study's random road, where a design is judged unless told otherwise.
DEFAULT_SCENARIO = SCENARIOS['iso8608']
#: Runs per batch call: as many designs x seeds as fit this many runs.
CHUNK_RUNS = 256


@dataclass(frozen=True)
class Objective:
    """A metric (or :data:`DERIVED` name) to minimise, or to maximise."""

    metric: str
    maximise: bool = False

    @property
    def sign(self) -> float:
        """1 to minimise, -1 to maximise: what the search minimises is ``sign * value``."""
        return -1.0 if self.maximise else 1.0

    @property
    def label(self) -> str:
        """How files and plots name it."""
        return {'rms_body_accel_wk': 'comfort', ROAD_HOLDING: ROAD_HOLDING}.get(
            self.metric, self.metric)

    def of(self, metrics: Mapping[str, np.ndarray]) -> np.ndarray:
        """Its value from metric arrays."""
        if self.metric in DERIVED:
            return np.maximum(*[metrics[m] for m in DERIVED[self.metric]])
        return metrics[self.metric]


#: Comfort and road holding, both minimised.
DEFAULT_OBJECTIVES = (Objective('rms_body_accel_wk'), Objective(ROAD_HOLDING))


@dataclass(frozen=True)
class Constraint:
    """``metric <= limit`` (``upper``) or ``metric >= limit``, on every run."""

    metric: str
    limit: float
    upper: bool

    def violation(self, runs: np.ndarray) -> np.ndarray:
        """By how much the worst of ``runs`` (designs, runs) breaks it (<= 0: it holds),
        relative to the limit."""
        worst = np.max(runs, axis=1) - self.limit if self.upper else (
            self.limit - np.min(runs, axis=1))
        return worst / max(abs(self.limit), 1e-12)


def _metric_name(name: str, what: str) -> str:
    if name not in METRIC_UNITS and name not in DERIVED:
        close = difflib.get_close_matches(name, [*METRIC_UNITS, *DERIVED], n=3)
        hint = f'; did you mean {" or ".join(close)}?' if close else ''
        raise ParameterError([f'{what} {name!r} is no metric{hint}'])
    return name


def parse_objectives(minimise: Sequence[str], maximise: Sequence[str]
                     ) -> tuple[Objective, ...]:
    """``--minimize`` / ``--maximize`` metrics, or the default two."""
    chosen = [Objective(_metric_name(m, 'objective')) for m in minimise] + [
        Objective(_metric_name(m, 'objective'), maximise=True) for m in maximise]
    return tuple(chosen) or DEFAULT_OBJECTIVES


def parse_constraints(upper: Sequence[str], lower: Sequence[str]) -> tuple[Constraint, ...]:
    """``--max METRIC=VALUE`` and ``--min METRIC=VALUE``."""
    constraints = []
    for texts, is_upper in ((upper, True), (lower, False)):
        for text in texts:
            name, sep, value = text.partition('=')
            try:
                limit = float(value)
            except ValueError:
                limit = float('nan')
            if not sep or not np.isfinite(limit):
                raise ParameterError([f'--{"max" if is_upper else "min"} {text!r}: expected '
                                      'METRIC=VALUE, e.g. peak_susp_travel_front=0.08'])
            constraints.append(Constraint(_metric_name(name, 'constraint'), limit, is_upper))
    return tuple(constraints)


def parse_bounds(tokens: Sequence[str]) -> list[Bound]:
    """``NAME LOW:HIGH ...`` of the command line (checked by ``check_bounds``)."""
    if len(tokens) % 2:
        raise ParameterError([f'free parameters come as NAME LOW:HIGH pairs; {tokens[-1]!r} '
                              'has no bounds'])
    bounds = []
    for name, text in zip(tokens[::2], tokens[1::2], strict=True):
        low, sep, high = text.partition(':')
        try:
            bounds.append(Bound(name, float(low), float(high)))
        except ValueError:
            sep = ''
        if not sep:
            raise ParameterError([f'{name} {text!r}: bounds are LOW:HIGH, e.g. 1000.0:8000.0'])
    return bounds


def parse_scenario(text: str) -> dict[str, Value]:
    """One ``--scenario "name:=value name:=value"``."""
    return dict(parse_override(word) for word in text.split())


@dataclass
class Search:
    """What to search, where, and how long (see :func:`search`)."""

    base: dict[str, Value]
    bounds: list[Bound]
    objectives: tuple[Objective, ...] = DEFAULT_OBJECTIVES
    constraints: tuple[Constraint, ...] = ()
    scenarios: list[dict[str, Value]] = field(default_factory=lambda: [dict(DEFAULT_SCENARIO)])
    road_seeds: int = 3
    population: int = 40
    generations: int = 20
    search_seed: int = 1

    @property
    def names(self) -> list[str]:
        """The free parameters' names."""
        return [b.name for b in self.bounds]

    def scenario_params(self) -> list[dict[str, Value]]:
        """Each scenario's validated parameters."""
        return [validate({**self.base, **overrides}) for overrides in self.scenarios]

    def seeds(self, params: Mapping[str, Value]) -> list[int]:
        """The road seeds of a scenario: several on a random road, else its own."""
        first = int(params['seed'])
        return list(range(first, first + self.road_seeds)) if params[
            'profile'] == 'iso8608' else [first]

    def check(self) -> None:
        """Refuse a search that cannot run, before anything runs."""
        problems = [f'{name} {value}: allowed {low} .. {high}{why}'
                    for name, value, low, high, why in (
                        ('--population', self.population, 4, 10000,
                         ' (NSGA-II needs at least 4)'),
                        ('--generations', self.generations, 1, 100000, ''),
                        ('--road-seeds', self.road_seeds, 1, 1000, ''))
                    if not low <= value <= high]
        if not self.scenarios:
            problems.append('a search needs at least one scenario')
        if problems:
            raise ParameterError(problems)
        for params in self.scenario_params():
            check_bounds(self.bounds, params)


@dataclass
class Runs:
    """Every run of the designs evaluated so far: ``metrics[name]`` is
    (designs, runs), the runs being each scenario's seeds in turn."""

    x: np.ndarray
    metrics: dict[str, np.ndarray]

    def extend(self, x: np.ndarray, metrics: Mapping[str, np.ndarray]) -> None:
        """Append designs ``x`` and their metrics."""
        self.x = np.vstack([self.x, x])
        for name, values in metrics.items():
            self.metrics[name] = np.vstack([self.metrics[name], values])


class Evaluator:
    """Runs designs on every scenario and seed, one batch call per chunk."""

    def __init__(self, search: Search, runner: Executor) -> None:
        self.search = search
        self.runner = runner
        self.scenarios = search.scenario_params()
        self.seeds = [search.seeds(p) for p in self.scenarios]

    @property
    def run_labels(self) -> list[tuple[int, int]]:
        """(scenario index, seed) of each run column."""
        return [(s, seed) for s, seeds in enumerate(self.seeds) for seed in seeds]

    def __call__(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """The metrics (designs, runs) of the designs ``x`` (designs, free names)."""
        names = (*self.search.names, 'seed')
        columns: list[dict[str, np.ndarray]] = []
        for params, seeds in zip(self.scenarios, self.seeds, strict=True):
            rows = [(*map(float, design), seed) for design in x for seed in seeds]
            tasks = [(params, names, rows[i:i + CHUNK_RUNS])
                     for i in range(0, len(rows), CHUNK_RUNS)]
            parts = list(self.runner.map(evaluate, tasks))
            columns.append({m: np.concatenate([p[m] for p in parts]).reshape(len(x), len(seeds))
                            for m in parts[0]})
        common = [m for m in columns[0] if all(m in c for c in columns)]
        return {m: np.hstack([c[m] for c in columns]) for m in common}


def objectives(search: Search, metrics: Mapping[str, np.ndarray]) -> np.ndarray:
    """(designs, objectives), each the mean over runs, negated where maximised."""
    return np.stack([o.sign * np.mean(o.of(metrics), axis=1)
                     for o in search.objectives], axis=1)


def violations(search: Search, metrics: Mapping[str, np.ndarray]) -> np.ndarray:
    """(designs, constraints): > 0 where a design breaks a constraint."""
    if not search.constraints:
        return np.zeros((len(next(iter(metrics.values()))), 0))
    return np.stack([c.violation(metrics[c.metric] if c.metric not in DERIVED else
                                 Objective(c.metric).of(metrics))
                     for c in search.constraints], axis=1)


def pareto_indices(search: Search, runs: Runs) -> np.ndarray:
    """The non-dominated designs among those that meet every constraint."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting
    feasible = np.nonzero(np.all(violations(search, runs.metrics) <= 0.0, axis=1))[0]
    if feasible.size == 0:
        return feasible
    front = NonDominatedSorting().do(objectives(search, runs.metrics)[feasible],
                                     only_non_dominated_front=True)
    chosen = feasible[np.sort(front)]
    # A design met twice is listed once.
    _, first = np.unique(runs.x[chosen], axis=0, return_index=True)
    return chosen[np.sort(first)]


def knee(values: np.ndarray) -> int:
    """The row of ``values`` (designs, objectives; minimised) closest to the ideal
    point, with each objective scaled to the front's range."""
    low, high = values.min(axis=0), values.max(axis=0)
    scaled = (values - low) / np.where(high > low, high - low, 1.0)
    return int(np.argmin(np.linalg.norm(scaled, axis=1)))


def design_entries(search: Search, evaluator: Evaluator, runs: Runs,
                   chosen: np.ndarray) -> list[dict[str, Any]]:
    """``pareto.json``'s entries of the designs ``chosen``."""
    labels = evaluator.run_labels
    entries = []
    for i in chosen:
        entry: dict[str, Any] = {
            'params': {n: float(v) for n, v in zip(search.names, runs.x[i], strict=True)},
            'objectives': {o.label: float(np.mean(o.of(runs.metrics)[i]))
                           for o in search.objectives},
            'metrics': {m: float(np.mean(v[i])) for m, v in runs.metrics.items()},
            'scenarios': [{'overrides': search.scenarios[s], 'seed': seed,
                           'metrics': {m: float(v[i, k]) for m, v in runs.metrics.items()}}
                          for k, (s, seed) in enumerate(labels)]}
        entries.append(entry)
    return entries


def _csv(search: Search, entries: Sequence[Mapping[str, Any]]) -> str:
    """One row per design and run: the free parameters, the run, its metrics."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator='\n')
    metrics = list(entries[0]['metrics']) if entries else list(METRIC_UNITS)
    labels = [o.label for o in search.objectives]
    writer.writerow(['design', *search.names, *labels, 'scenario', 'seed', *metrics])
    for number, entry in enumerate(entries):
        for run in entry['scenarios']:
            writer.writerow([number, *entry['params'].values(),
                             *entry['objectives'].values(),
                             ' '.join(override_text(k, v) for k, v in run['overrides'].items()),
                             run['seed'], *[run['metrics'][m] for m in metrics]])
    return buffer.getvalue()


def pick_names(search: Search) -> list[str]:
    """The picks' file stems: the best of each objective, then the knee."""
    return [f'best_{o.label}' for o in search.objectives] + ['knee']


def picks(search: Search, entries: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """Index in ``entries`` of each pick (:func:`pick_names`)."""
    if not entries:
        return {}
    values = np.array([[o.sign * e['objectives'][o.label]
                        for o in search.objectives] for e in entries])
    chosen = {f'best_{o.label}': int(np.argmin(values[:, k]))
              for k, o in enumerate(search.objectives)}
    chosen['knee'] = knee(values)
    return chosen


def car_params(search: Search, design: Mapping[str, float]) -> dict[str, Value]:
    """A pick's parameter file: the base's values that differ from the defaults,
    then the design's (the scenario's road comes from the run's own -p)."""
    standard = defaults()
    changed = {n: v for n, v in search.base.items() if v != standard[n]}
    return {**changed, **design}


def write_generation(output: Path, search: Search, entries: list[dict[str, Any]],
                     baselines: Mapping[str, Mapping[str, float]]) -> None:
    """The files of one generation, written together (see the module)."""
    chosen = picks(search, entries)
    with deferred_interrupt():
        atomic_write_json(output / 'pareto.json', entries)
        atomic_write_text(output / 'pareto.csv', _csv(search, entries))
        atomic_write_json(output / 'baselines.json', baselines)
        first = entries[0]['scenarios'][0] if entries else None
        # A pick of an earlier search in the same directory must not outlive it.
        for stem in set(pick_names(search)) - set(chosen):
            (output / f'{stem}.yaml').unlink(missing_ok=True)
        for stem, index in chosen.items():
            entry = entries[index]
            rerun = ' '.join(f'-p {override_text(k, v)}' for k, v in first['overrides'].items())
            comment = (f'{stem} of fullcar-sim optimize: ' + ', '.join(
                f'{k} {v:.4g}' for k, v in entry['objectives'].items())
                + f'\nmean over {len(entry["scenarios"])} runs; to run it on the first:'
                f'\nfullcar-sim run --params-file {stem}.yaml {rerun} -p seed:={first["seed"]}')
            write_params_file(output / f'{stem}.yaml', car_params(search, entry['params']),
                              comment)


def baseline_metrics(search: Search, evaluator: Evaluator) -> dict[str, dict[str, float]]:
    """Mean metrics of the base car and, if it carries motors, of the same car
    without them (the standard car), over the same runs."""
    cars = {'baseline': dict(search.base)}
    if float(search.base['motor_mass']) > 0.0:
        cars['standard'] = {**search.base, 'motor_mass': 0.0}
    result = {}
    for label, params in cars.items():
        single = dataclasses.replace(search, base=validate(params))
        one = Evaluator(single, evaluator.runner)(
            np.array([[float(params[n]) for n in search.names]]))
        result[label] = {**{m: float(np.mean(v)) for m, v in one.items()},
                         **{o.label: float(np.mean(o.of(one))) for o in search.objectives}}
    return result


def plot_front(output: Path, search: Search, entries: Sequence[Mapping[str, Any]],
               runs: Runs, baselines: Mapping[str, Mapping[str, float]]) -> Optional[Path]:
    """``pareto.png``: every design, the front, the baselines, and the designs
    that beat the base car on both plotted objectives."""
    if len(search.objectives) < 2:
        return None
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    first, second = search.objectives[:2]
    every = objectives(search, runs.metrics)
    sign = np.array([first.sign, second.sign])
    figure, axis = plt.subplots(figsize=(8, 6))
    axis.scatter(every[:, 0] * sign[0], every[:, 1] * sign[1], s=6, color='0.75',
                 label=f'evaluated ({len(every)})')
    front = np.array([[e['objectives'][first.label], e['objectives'][second.label]]
                      for e in entries]).reshape(-1, 2)
    base = baselines['baseline']
    better = np.all(front * sign < np.array([base[first.label], base[second.label]]) * sign,
                    axis=1)
    order = np.argsort(front[:, 0])
    axis.plot(front[order, 0], front[order, 1], 'o-', color='tab:blue', markersize=4,
              label=f'Pareto front ({len(front)})')
    if np.any(better):
        axis.scatter(front[better, 0], front[better, 1], s=40, facecolors='none',
                     edgecolors='tab:green', linewidths=1.5,
                     label=f'beat the baseline on both ({int(better.sum())})')
    markers = {'baseline': ('s', 'tab:red', 'baseline car (as configured)'),
               'standard': ('^', 'black', 'standard car (no motors)')}
    if float(search.base['motor_mass']) > 0.0:
        markers['baseline'] = ('s', 'tab:red',
                               f"in-wheel car ({float(search.base['motor_mass']):g} kg motors)")
    for label, values in baselines.items():
        marker, color, text = markers[label]
        axis.scatter([values[first.label]], [values[second.label]], marker=marker, s=80,
                     color=color, label=text, zorder=5)
    for stem, index in picks(search, entries).items():
        axis.annotate(stem, front[index], textcoords='offset points', xytext=(6, 6),
                      fontsize='small')
    units = {o.label: METRIC_UNITS.get(o.metric, '') for o in (first, second)}
    axis.set_xlabel(f'{first.label}: {first.metric}' + (f' ({units[first.label]})'
                                                          if units[first.label] else ''))
    axis.set_ylabel(f'{second.label}: ' + (
        'the larger dyn_load_coefficient of front and rear' if second.metric == ROAD_HOLDING
        else second.metric) + (f' ({units[second.label]})' if units[second.label] else ''))
    roads = ', '.join(road_title(p) for p in search.scenario_params())
    axis.set_title(f'NSGA-II over {", ".join(search.names)}\n{roads}', fontsize='medium')
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize='small')
    path = save_figure(figure, output / 'pareto.png')
    return path


def read_front(directory: Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The entries of ``directory/pareto.json`` and its ``baselines.json``, as
    ``fullcar-sim optimize`` wrote them; refused with the reason otherwise."""
    import json
    path = Path(directory) / 'pareto.json'
    try:
        entries = json.loads(path.read_text())
        baselines = json.loads((Path(directory) / 'baselines.json').read_text())
    except (OSError, ValueError) as error:
        raise ParameterError([f'{directory}: not the output of fullcar-sim optimize '
                              f'({error})']) from error
    if not entries:
        raise ParameterError([f'{path}: the front is empty (no design met every constraint)'])
    return entries, baselines


def plot_fronts(output: Path, fronts: Mapping[str, Path]) -> Path:
    """One figure of several ``fullcar-sim optimize`` fronts (``{label: directory}``),
    on their first two objectives, which must be the same in every one, with the
    standard car of the first; written to ``output`` (a .png)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    read = {label: read_front(directory) for label, directory in fronts.items()}
    labels = {label: tuple(entries[0]['objectives'])[:2] for label, (entries, _) in read.items()}
    first_label, axes = next(iter(labels.items()))
    if len(axes) < 2:
        raise ParameterError([f'{fronts[first_label]}: its front has one objective; '
                              'a figure of fronts needs two'])
    differing = {label: list(names) for label, names in labels.items() if names != axes}
    if differing:
        raise ParameterError([f'the fronts must share their objectives {list(axes)}; '
                              f'these do not: {differing}'])
    figure, axis = plt.subplots(figsize=(8, 6))
    for label, (entries, baselines) in read.items():
        front = np.array([[e['objectives'][axes[0]], e['objectives'][axes[1]]]
                          for e in entries])
        order = np.argsort(front[:, 0])
        line, = axis.plot(front[order, 0], front[order, 1], 'o-', markersize=3,
                          label=f'{label} ({len(front)} designs)')
        base = baselines['baseline']
        axis.scatter([base[axes[0]]], [base[axes[1]]], marker='s', s=50,
                     color=line.get_color(), zorder=5)
    standard = next(iter(read.values()))[1].get('standard')
    if standard is not None:
        axis.scatter([standard[axes[0]]], [standard[axes[1]]], marker='^', s=80,
                     color='black', zorder=5,
                     label=f'standard car (no motors, as {first_label} is configured)')
    axis.set_xlabel(axes[0] + (' (Wk RMS, m/s²)' if axes[0] == 'comfort' else ''))
    axis.set_ylabel(axes[1] + (': the larger dyn_load_coefficient of front and rear'
                               if axes[1] == 'road_holding' else ''))
    axis.set_title('Pareto fronts (squares: each search\'s configured car)', fontsize='medium')
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize='small')
    path = save_figure(figure, Path(output))
    return path


def search(spec: Search, output: Path, runner: Optional[Executor] = None,
           progress: Optional[Progress] = None) -> list[dict[str, Any]]:
    """Run NSGA-II and write its files into ``output`` (see the module); return the
    final front's entries.  The same ``search_seed`` gives the same files."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.callback import Callback
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    spec = dataclasses.replace(spec, base=validate(spec.base))
    spec.check()
    output = Path(output)
    evaluator = Evaluator(spec, runner or InProcess())
    baselines = baseline_metrics(spec, evaluator)
    names = spec.names
    runs = Runs(np.empty((0, len(names))), {})
    state: dict[str, Any] = {'entries': []}

    class _Problem(Problem):
        def __init__(self) -> None:
            super().__init__(n_var=len(names), n_obj=len(spec.objectives),
                             n_ieq_constr=len(spec.constraints),
                             xl=np.array([b.low for b in spec.bounds]),
                             xu=np.array([b.high for b in spec.bounds]))

        def _evaluate(self, x: np.ndarray, out: dict, *args: Any, **kwargs: Any) -> None:
            metrics = evaluator(x)
            if not runs.metrics:
                runs.metrics.update({m: np.empty((0, v.shape[1])) for m, v in metrics.items()})
            runs.extend(x, metrics)
            out['F'] = objectives(spec, metrics)
            if spec.constraints:
                out['G'] = violations(spec, metrics)

    class _EachGeneration(Callback):
        def notify(self, algorithm: Any) -> None:
            entries = design_entries(spec, evaluator, runs, pareto_indices(spec, runs))
            write_generation(output, spec, entries, baselines)
            state.update(entries=entries, evaluated=len(runs.x))
            if progress is not None:
                progress(algorithm.n_gen / spec.generations)

    try:
        minimize(_Problem(), NSGA2(pop_size=spec.population), ('n_gen', spec.generations),
                 seed=spec.search_seed, callback=_EachGeneration(), verbose=False)
    finally:
        if state['entries']:
            finished = Runs(runs.x[:state['evaluated']],
                            {m: v[:state['evaluated']] for m, v in runs.metrics.items()})
            plot_front(output, spec, state['entries'], finished, baselines)
    return state['entries']
