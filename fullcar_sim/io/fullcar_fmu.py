"""The FMI 2.0 co-simulation slave that ``fullcar-sim export-fmu`` packs.

pythonfmu's wrapper loads this file from the FMU's resources, beside a copy of
:mod:`fullcar_sim.core` and ``parameters.json`` (the start values the FMU was
exported with).  It is a thin adapter of
:class:`fullcar_sim.core.sim.cosim.CoSimulation`: parameters, inputs and outputs are
its ports and the schema's parameters.  Every refusal is logged with the
schema's message and changes nothing; pythonfmu turns an exception in a
setter into a fatal error, so a refused value is returned by the next call
that can fail: the end of the initialization, or the next step (discarded).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

# Absolute imports: pythonfmu runs this file as the FMU's top-level script, beside
# the copy of the package in its resources.
from fullcar_sim.core.config.run_config import RunConfig
from fullcar_sim.core.config.schema import ParameterError
from fullcar_sim.core.sim.cosim import (
    COSIM_PARAMETERS,
    INPUT_PORTS,
    OUTPUT_PORTS,
    CoSimulation,
    check_values,
    tunable,
)
from fullcar_sim.core.sim.integrator import DivergenceError

#: The file of start values in the FMU's resources.
PARAMETERS_FILE = 'parameters.json'
_VARIABLES = {float: Real, int: Integer, bool: Boolean, str: String}


class FullCar(Fmi2Slave):
    """The full car of fullcar_sim, stepped in whole road intervals."""

    author = 'fullcar_sim developers'
    description = ('Full-vehicle ride model with in-wheel motors (fullcar_sim): inputs held '
                   'over each step, which must be a whole number of road intervals')

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        stored = json.loads((Path(self.resources) / PARAMETERS_FILE).read_text())
        self.values: dict[str, Any] = dict(stored['parameters'])
        self.road_input: bool = bool(stored['road_input'])
        self.inputs = np.zeros(len(INPUT_PORTS))
        self.cosim: Optional[CoSimulation] = None
        self.duration: Optional[float] = None
        self.refusals: list[str] = []
        for spec in COSIM_PARAMETERS:
            variability = (Fmi2Variability.tunable if tunable(spec) else Fmi2Variability.fixed)
            self.register_variable(_VARIABLES[spec.kind](
                spec.name, causality=Fmi2Causality.parameter, variability=variability,
                description=f'{spec.description} [{spec.range_text()}]',
                getter=self._getter(spec.name), setter=self._setter(spec.name, spec.kind)))
        self.register_variable(Boolean(
            'road_input', causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            description='true: the road comes from the road.height inputs; false: the car '
                        'drives its own road (profile and its parameters)',
            getter=lambda: self.road_input, setter=self._set_road_input))
        for index, port in enumerate(INPUT_PORTS):
            self.register_variable(Real(
                port.name, causality=Fmi2Causality.input, description=port.description,
                getter=self._input_getter(index), setter=self._input_setter(index)))
        for port in OUTPUT_PORTS:
            self.register_variable(Real(
                port.name, causality=Fmi2Causality.output, description=port.description,
                getter=self._output_getter(port.name)))

    def _getter(self, name: str) -> Callable[[], Any]:
        return lambda: self.values[name]

    def _setter(self, name: str, kind: type) -> Callable[[Any], None]:
        def assign(value: Any) -> None:
            value = kind(value)
            try:
                if self.cosim is None:
                    check_values({name: value})
                else:
                    self.cosim.update({name: value})
            except ParameterError as error:
                self._refuse(str(error))
                return
            self.values[name] = value
        return assign

    def _refuse(self, message: str) -> None:
        # pythonfmu makes an exception in a setter fatal: the refusal is logged
        # now and returned by the next call that can fail as an error.
        self.log(message, Fmi2Status.error)
        self.refusals.append(message)

    def _set_road_input(self, value: bool) -> None:
        if self.cosim is not None:
            self._refuse('road_input is fixed: it can be set only before the initialization ends')
            return
        self.road_input = bool(value)

    def _input_getter(self, index: int) -> Callable[[], float]:
        return lambda: float(self.inputs[index])

    def _input_setter(self, index: int) -> Callable[[float], None]:
        def assign(value: float) -> None:
            self.inputs[index] = float(value)
        return assign

    def _output_getter(self, name: str) -> Callable[[], float]:
        def read() -> float:
            return 0.0 if self.cosim is None else self.cosim.outputs[name]
        return read

    def setup_experiment(self, start_time: float, stop_time: Optional[float],
                         tolerance: Optional[float]) -> None:
        """The car's own road is built for the experiment's length, when it has one."""
        if stop_time is not None and stop_time > start_time:
            self.duration = float(stop_time - start_time)

    def exit_initialization_mode(self) -> None:
        """Check the whole set of parameters and build the car; a refused start value
        or set fails the initialization."""
        try:
            if self.refusals:
                raise ParameterError(self.refusals)
            self.cosim = CoSimulation(RunConfig.from_values(self.values), self.road_input,
                                      self.duration, self.inputs)
        except ParameterError as error:
            self.log(str(error), Fmi2Status.error)
            raise
        except Exception as error:
            # pythonfmu reports an exception only as "fatal": say what it was.
            self.log(f'{type(error).__name__}: {error}', Fmi2Status.fatal)
            raise

    def do_step(self, current_time: float, step_size: float) -> bool:
        """One communication step; refused (False, with the reason logged) as a whole,
        as is the first step after a refused change of a parameter."""
        if self.cosim is None:
            self.log('the FMU was not initialized', Fmi2Status.error)
            return False
        if self.refusals:
            self.log(f'not stepped: refused since the last step: {"; ".join(self.refusals)}',
                     Fmi2Status.error)
            self.refusals.clear()
            return False
        try:
            self.cosim.step(current_time, step_size, self.inputs)
        except (ParameterError, DivergenceError) as error:
            self.log(str(error), Fmi2Status.error)
            return False
        return True
