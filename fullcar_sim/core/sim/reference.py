"""The same model as continuous equations, for reference solutions and comparisons.

:class:`ContinuousModel` gives ``dstate/dt`` with exactly the inputs
:func:`fullcar_sim.core.sim.integrator.simulate` uses (road samples joined by straight
lines, the manoeuvre's steering angle, constant torques), so any ODE solver
can be run on it and compared.  :func:`reference_states` is the tight
reference: DOP853 at rtol 1e-10, one road interval at a time because the road
input has a kink at every sample.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..config.run_config import RunConfig
from ..driver.manoeuvre import steering_angle, wheel_torques
from ..road.build import road_samples, run_profile
from ..vehicle.model import N_NL, N_TIRE, N_XH, vehicle_from_config
from .commands import kernel_commands
from .integrator import with_reference_angle
from .kernel import initial_horizontal, nonlinear_forces


class ContinuousModel:
    """``dstate/dt`` of the full model; state = ``[xv (the layout's), xh]``."""

    def __init__(self, config: RunConfig) -> None:
        self.config = with_reference_angle(config)
        self.vehicle = vehicle_from_config(self.config)
        self.a, self.b_height, self.b_rate, self.b_force = self.vehicle.state_space()
        self.packed = self.vehicle.packed()
        self.n_xv = self.vehicle.layout.n_xv
        self.torque = wheel_torques(self.config.manoeuvre)
        self.rate = self.config.road.road_rate
        self.intervals = int(round(self.config.simulator.duration * self.rate))
        self.road = road_samples(run_profile(self.config), self.config.road, 0, self.intervals + 1,
                                 self.vehicle.wheelbase)
        self._forces = np.empty(N_NL)
        self._horizontal = np.empty(N_XH)
        self._tires = np.empty(N_TIRE)
        self._command = kernel_commands(1)[0]
        self._accel = np.empty(3)
        self._act = np.empty(4)
        self._coef = np.empty(4)

    def initial_state(self) -> np.ndarray:
        """Static equilibrium, moving at ``speed``."""
        return np.concatenate((np.zeros(self.n_xv), initial_horizontal(
            self.config.road.speed, self.vehicle.initial_lag)))

    def road_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Road heights and their rate under the wheels at time ``t`` (s)."""
        k = min(max(int(t * self.rate), 0), self.intervals - 1)
        slope = (self.road[k + 1] - self.road[k]) * self.rate
        return self.road[k] + slope * (t - k / self.rate), slope

    def derivative(self, t: float, state: np.ndarray) -> np.ndarray:
        """``dstate/dt`` at time ``t``."""
        heights, slope = self.road_at(t)
        steer = float(steering_angle(self.config, np.array([t]), self.vehicle.wheelbase)[0])
        xv, xh = state[:self.n_xv], state[self.n_xv:]
        nonlinear_forces(xv, xh, heights, slope, steer, self.torque, self._command, self.packed,
                         self._forces, self._horizontal, self._tires, self._accel, self._act,
                         self._coef)
        return np.concatenate((self.a @ xv + self.b_height @ heights + self.b_rate @ slope
                               + self.b_force @ self._forces, self._horizontal))


def reference_states(config: RunConfig, method: str = 'DOP853',
                     rtol: float = 1e-10, atol: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """States ``[xv, xh]`` (n, n_xv + N_XH) at every road sample time (n,) of the run."""
    model = ContinuousModel(config)
    state = model.initial_state()
    states = [state.copy()]
    for k in range(model.intervals):
        t0, t1 = k / model.rate, (k + 1) / model.rate
        solution = solve_ivp(model.derivative, (t0, t1), state, method=method, rtol=rtol,
                             atol=atol, first_step=min(1e-3, t1 - t0))
        state = solution.y[:, -1]
        states.append(state.copy())
    return np.arange(model.intervals + 1) / model.rate, np.array(states)
