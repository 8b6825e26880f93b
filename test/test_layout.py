"""The packed parameters' and the explicit state's layout: generated from one
table each, and every slot read by the kernel."""

import ast
import itertools
from pathlib import Path

import numpy as np
import pytest

from fullcar_sim.core.config.schema import GRAVITY, defaults, validate
from fullcar_sim.core.vehicle import model
from fullcar_sim.core.vehicle.model import (
    N_BASE_Q,
    N_HORIZONTAL,
    N_P,
    N_XH,
    OUTPUT_FIELDS,
    P_GAIN,
    PACKED_LAYOUT,
    XH_LAYOUT,
    vehicle_from_params,
)

PACKAGE = Path(__file__).resolve().parent.parent / 'fullcar_sim'
KERNEL = PACKAGE / 'core' / 'sim' / 'kernel.py'
#: Slots the kernel module does not read, each with who reads it and why.
READ_ELSEWHERE: dict[str, str] = {}


@pytest.mark.parametrize('layout, size', [(PACKED_LAYOUT, N_P), (XH_LAYOUT, N_XH)],
                         ids=['packed', 'xh'])
def test_the_slots_are_contiguous_and_do_not_overlap(layout, size):
    assert layout[0].offset == 0
    for before, after in itertools.pairwise(layout):
        assert after.offset == before.offset + before.width, (before, after)
    assert all(slot.width > 0 for slot in layout)
    assert layout[-1].offset + layout[-1].width == size
    covered = np.concatenate([np.arange(s.offset, s.offset + s.width) for s in layout])
    np.testing.assert_array_equal(covered, np.arange(size))
    assert len({slot.name for slot in layout}) == len(layout)


def test_the_index_constants_are_the_tables_offsets():
    for slot in PACKED_LAYOUT + XH_LAYOUT:
        assert getattr(model, slot.name) == slot.offset, slot
    named = {name for name, value in vars(model).items()
             if name.startswith(('P_', 'XH_')) and isinstance(value, int)}
    assert named - {slot.name for slot in PACKED_LAYOUT + XH_LAYOUT} == {'P_GAIN'}
    assert P_GAIN == N_P  # the LQR's gains, of a width that varies, come last


def test_the_horizontal_states_are_the_outputs_x_to_distance():
    start = OUTPUT_FIELDS.index('x')
    names = tuple(slot.name.removeprefix('XH_').lower() for slot in XH_LAYOUT[:N_HORIZONTAL])
    assert OUTPUT_FIELDS[start:start + N_HORIZONTAL] == names
    assert names == ('x', 'y', 'yaw', 'vx', 'vy', 'yaw_rate', 'distance')


def expected_slots(vehicle):
    """Each packed slot's values, from the vehicle's own attributes."""
    v = vehicle
    return {
        'P_X': v.corner_x, 'P_Y': v.corner_y, 'P_FT0': v.static_tire_load,
        'P_KT': v.tire_stiffness, 'P_CT': v.tire_damping, 'P_FS0': v.static_spring_force,
        'P_K': v.spring_rate, 'P_C': v.damping, 'P_MU': v.friction,
        'P_C1': v.cornering_c1, 'P_C2': v.cornering_c2, 'P_SHAPE': v.shape_factor,
        'P_RW': v.wheel_radius, 'P_HCG': v.cg_height,
        'P_MASS': v.sprung_mass + v.unsprung_mass.sum() + v.motor_body_mass.sum(),
        'P_IZ': v.inertia_yaw, 'P_KM': v.mount_stiffness, 'P_CM': v.mount_damping,
        'P_FM0': v.motor_body_mass * GRAVITY,
        # The front motors hang on mounts: their bodies follow the base coordinates.
        'P_MOTOR': [N_BASE_Q, N_BASE_Q + 1, -1, -1],
        'P_LAW': model.LAW_LQR, 'P_SKY': v.skyhook_gain, 'P_GND': v.groundhook_gain,
        'P_FMAX': v.force_limit, 'P_TAU': v.time_constant, 'P_CMIN': v.damping_min,
        'P_CMAX': v.damping_max, 'P_J': v.wheel_inertia, 'P_DX': v.carcass_damping,
        'P_SIGMA': v.relaxation_length, 'P_KX': v.slip_stiffness,
        'P_SHAPE_X': v.shape_factor_long, 'P_ROLL': v.rolling_resistance,
        'P_DRAG': v.drag_factor, 'P_DRAG_H': v.drag_height, 'P_VHOLD': v.speed_hold,
        'P_MROLL': v.rolling_mass, 'P_SHARE': v.drive_share, 'P_PREVIEW': v.preview_time,
        'P_LANE': v.lane_centre_line, 'P_RADIUS': v.circle_radius, 'P_VRAMP': v.speed_ramp,
        'P_TMAX': v.motor_torque_limit, 'P_TV': v.vectoring_share,
        'P_PMAX': v.motor_power_limit,
        'P_TLAW': model.TORQUE_LAWS.index('torque_vectoring_traction'),
        'P_UTARGET': v.target_understeer_ratio * v.understeer_gradient,
        'P_KAPPA': v.slip_ratio_limit, 'P_MMAX': v.vectoring_moment_max,
    }


def test_packed_places_each_slots_value_at_its_offset():
    # A car on which every slot has a value of its own, so that two slots
    # swapped would be seen: motors hung at the front only, the LQR with a lag,
    # vectoring, a free speed held and ramped on the circle, drag off the CG.
    params = validate({**defaults(), 'motor_mass': 30.0, 'motor_mount': 'dynamic_damper',
                       'motor_axles': 'front', 'driven_axles': 'front',
                       'suspension_control': 'lqr', 'actuator_time_constant': 0.01,
                       'torque_control': 'torque_vectoring_traction',
                       'manoeuvre': 'steady_state_circle', 'speed': 12.0, 'speed_end': 15.0,
                       'drag_height_above_cg': 0.25})
    vehicle = vehicle_from_params(params)
    packed = vehicle.packed()
    expected = expected_slots(vehicle)
    assert set(expected) == {slot.name for slot in PACKED_LAYOUT}
    values = [np.atleast_1d(np.asarray(expected[s.name], dtype=float)) for s in PACKED_LAYOUT]
    for i, a in enumerate(values):
        assert not any(a.shape == b.shape and np.array_equal(a, b) for b in values[i + 1:]), \
            f'{PACKED_LAYOUT[i].name} is not told apart from another slot'
    for slot, value in zip(PACKED_LAYOUT, values, strict=True):
        np.testing.assert_array_equal(packed[slot.offset:slot.offset + slot.width], value,
                                      err_msg=slot.name)
    gain = vehicle.feedback_gain
    assert gain.size > 0
    np.testing.assert_array_equal(packed[N_P:].reshape(-1, 4).T, gain)


def names_read(path):
    """Every name the module at ``path`` reads (imports are not reads)."""
    return {node.id for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load)}


def test_every_slot_is_read_by_the_kernel():
    read = names_read(KERNEL)
    unread = [slot.name for slot in PACKED_LAYOUT + XH_LAYOUT
              if slot.name not in read and slot.name not in READ_ELSEWHERE]
    assert unread == [], f'slots that sim/kernel.py never reads: {unread}'
    assert 'P_GAIN' in read
