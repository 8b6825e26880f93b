"""An independent frequency-domain model of the car's linear equations on an ISO 8608
road, for the tests: written out here from the parameters, not from the package's
model.  Wheels, body, optional motor bodies on mounts, and an optional active
skyhook force; every tire on the road."""

import math

import numpy as np

from fullcar_sim.core.analysis.metrics import wk_gain
from fullcar_sim.core.road.profiles import ISO8608_BAND, iso8608_psd


def axle(p, name):
    return np.array([p[f'{name}_front']] * 2 + [p[f'{name}_rear']] * 2)


def matrices(config):
    """M, C, K (n x n) and the road forcing (n x 4) of the car of ``config`` (a
    RunConfig): body heave, roll and pitch, four wheels, then four motor bodies when
    ``motor_mount`` is a damper."""
    p = config.to_values()
    hung = p['motor_mount'] == 'dynamic_damper' and p['motor_mass'] > 0.0
    n = 11 if hung else 7
    lf, lr, half = p['cg_to_front_axle'], p['cg_to_rear_axle'], 0.5 * p['track_width']
    x = np.array([lf, lf, -lr, -lr])
    y = np.array([half, -half, half, -half])
    wheels = axle(p, 'unsprung_mass') + (0.0 if hung else p['motor_mass'])
    mass = np.concatenate(([p['sprung_mass'], p['roll_inertia'], p['pitch_inertia']], wheels,
                           np.full(4, p['motor_mass']) if hung else []))
    stiffness, damping = np.zeros((n, n)), np.zeros((n, n))
    k_t = axle(p, 'tire_stiffness')
    for i in range(4):
        body = np.zeros(n)
        body[[0, 1, 2]] = [1.0, y[i], -x[i]]          # the body's height at corner i
        spring = -body
        spring[3 + i] = 1.0                           # compression: wheel minus body
        stiffness += axle(p, 'spring_rate')[i] * np.outer(spring, spring)
        damping += axle(p, 'damping')[i] * np.outer(spring, spring)
        stiffness[3 + i, 3 + i] += k_t[i]
        if hung:
            mount = np.zeros(n)
            mount[[3 + i, 7 + i]] = [1.0, -1.0]
            stiffness += axle(p, 'motor_mount_stiffness')[i] * np.outer(mount, mount)
            damping += axle(p, 'motor_mount_damping')[i] * np.outer(mount, mount)
        if p['suspension_control'] == 'active_skyhook':
            # u = -c_sky (body velocity at the corner), up on the body, down on the wheel
            damping += p['skyhook_damping'] * np.outer(-spring, body)
    forcing = np.zeros((n, 4))
    forcing[3:7] = np.diag(k_t)
    return np.diag(mass), damping, stiffness, forcing


def random_road_rms(config):
    """RMS of the Wk-weighted body acceleration and of the front and rear dynamic tire
    loads of ``config`` (a RunConfig).  The simulator's road is the road's samples
    joined by straight lines: the samples' spectrum (periodic in the road rate) times
    sinc^4 of the hold."""
    p = config.to_values()
    mass, damping, stiffness, forcing = matrices(config)
    n = mass.shape[0]
    speed, rate = p['speed'], float(p['road_rate'])
    delay_time = (p['cg_to_front_axle'] + p['cg_to_rear_axle']) / speed
    frequency = np.arange(0.01, 300.0, 0.005)
    omega = 2 * np.pi * frequency
    dynamic = (-omega[:, None, None] ** 2 * mass + 1j * omega[:, None, None] * damping
               + stiffness)
    response = np.linalg.solve(dynamic, np.broadcast_to(forcing, (omega.size, n, 4)))
    accel = -omega[:, None] ** 2 * response[:, 0, :] * wk_gain(frequency)[:, None]
    k_t = axle(p, 'tire_stiffness')
    tire = k_t * (np.eye(4) - response[:, 3:7, :])            # (f, load i, input j)

    def two_sided(f):
        spatial = np.abs(f) / speed
        inside = (spatial >= ISO8608_BAND[0]) & (spatial <= ISO8608_BAND[1])
        return np.where(inside, iso8608_psd(np.maximum(spatial, 1e-9), p['road_class']),
                        0.0) / (2 * speed)

    road = np.sinc(frequency / rate) ** 4 * sum(two_sided(frequency - m * rate)
                                                for m in range(-3, 4))
    delay = np.exp(-1j * omega * delay_time)
    variance = {'wk': 0.0, 'front': 0.0, 'rear': 0.0}
    for front, rear in ((0, 2), (1, 3)):   # each track: a front wheel, then its rear wheel
        track_accel = accel[:, front] + accel[:, rear] * delay
        variance['wk'] += 2 * np.trapezoid(np.abs(track_accel) ** 2 * road, frequency)
        track_tire = tire[:, :, front] + tire[:, :, rear] * delay[:, None]
        loads = np.abs(track_tire) ** 2 * road[:, None]
        variance['front'] += np.trapezoid(loads[:, :2].sum(axis=1), frequency)
        variance['rear'] += np.trapezoid(loads[:, 2:].sum(axis=1), frequency)
    # the mean over an axle's two corners: (2 x one-sided variance) / 2
    return {name: math.sqrt(v) for name, v in variance.items()}
