"""The typed run configuration: one field per schema entry, of its type, in its
group's section; values in, the same values out; refusals as the schema's."""

import dataclasses
import typing

import pytest

from fullcar_sim.core.config import run_config
from fullcar_sim.core.config.run_config import SECTIONS, RunConfig
from fullcar_sim.core.config.schema import GROUPS, SCHEMA, ParameterError, defaults


def fields_by_section():
    """``{group: {field name: declared type}}`` of every section class."""
    return {group: typing.get_type_hints(section, vars(run_config))
            for group, section in SECTIONS.items()}


def mismatches(schema, sections):
    """What keeps ``schema`` (specs) and ``sections`` ({group: {field: type}}) apart."""
    problems = []
    placed = {}
    for group, fields in sections.items():
        for name in fields:
            placed.setdefault(name, []).append(group)
    for spec in schema:
        groups = placed.get(spec.name, [])
        if groups != [spec.group]:
            problems.append(f'{spec.name} ({spec.group}) is in sections {groups}')
        elif sections[spec.group][spec.name] is not type(spec.default):
            problems.append(f'{spec.name} is {sections[spec.group][spec.name]}, '
                            f'not {type(spec.default).__name__}')
    known = {spec.name for spec in schema}
    problems += [f'{name} has no schema entry' for name in placed if name not in known]
    return problems


def test_every_schema_entry_is_one_field_of_its_type_in_its_groups_section():
    assert set(SECTIONS) == set(GROUPS)
    assert [f.name for f in dataclasses.fields(RunConfig)] == list(GROUPS)
    assert mismatches(SCHEMA, fields_by_section()) == []


def test_the_check_finds_a_schema_entry_without_a_field_and_a_field_without_one():
    sections = fields_by_section()
    moved = {group: dict(fields) for group, fields in sections.items()}
    del moved['vehicle']['motor_mass']
    moved['road']['motor_mass'] = float
    moved['tire']['grip_bonus'] = float
    moved['vehicle']['sprung_mass'] = int
    problems = mismatches(SCHEMA, moved)
    assert "motor_mass (vehicle) is in sections ['road']" in problems
    assert 'grip_bonus has no schema entry' in problems
    assert any(p.startswith('sprung_mass is <class') for p in problems)


def test_values_go_in_and_come_back_out_unchanged():
    values = {**defaults(), 'motor_mass': 30.0, 'profile': 'iso8608', 'seed': 7,
              'tracks_correlated': True}
    config = RunConfig.from_values(values)
    assert config.to_values() == values
    assert config.vehicle.motor_mass == 30.0 and config.road.seed == 7
    assert config.road.tracks_correlated is True
    assert RunConfig.from_values(config.to_values()) == config
    assert hash(RunConfig.from_values(values)) == hash(config)


def test_a_replaced_value_is_validated_and_the_original_keeps_its_own():
    config = RunConfig.defaults()
    heavier = config.replace(motor_mass=45.0)
    assert heavier.vehicle.motor_mass == 45.0 and config.vehicle.motor_mass == 0.0
    with pytest.raises(ParameterError, match=r'motor_mass=30 has type int.*write 30.0'):
        config.replace(motor_mass=30)
    with pytest.raises(ParameterError, match="did you mean motor_mass"):
        RunConfig.from_values({'motor_mas': 30.0})
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.vehicle.motor_mass = 1.0


def test_the_derived_facts_follow_the_manoeuvre_and_the_speeds():
    straight = RunConfig.defaults()
    assert not straight.speed_is_free and not straight.speed_is_held
    circle = straight.replace(manoeuvre='steady_state_circle', speed=8.0, speed_end=12.0)
    assert circle.speed_is_free and circle.speed_is_held
    assert circle.target_speeds == (8.0, 12.0)
    assert straight.replace(speed=15.0).target_speeds == (15.0, 15.0)
    # The road a run needs: the distance at its highest target speed for the run
    # and a second, with the margin of a road at constant speed, and a metre.
    assert circle.replace(duration=10.0).road_length == 12.0 * 11.0 * 1.0 + 1.0
    assert straight.replace(road_length=500.0).road_length == 500.0
