"""The README stays true to the code: its parameter table and its commands."""

import runpy
import sys
from pathlib import Path

import pytest

from fullcar_sim.core.schema import markdown_table

REPO = Path(__file__).resolve().parent.parent
README = (REPO / 'README.md').read_text()


def test_parameter_table_is_the_generated_one():
    start = README.index('<!-- parameter table')
    end = README.index('<!-- end of parameter table -->')
    table = README[start:end].split('\n', 1)[1].strip()
    assert table == markdown_table(), "regenerate the table: fullcar-sim params"


def test_both_commands_are_at_the_top():
    top = README[:README.index('## Install')]
    assert 'make run' in top and 'make test' in top
    assert 'make test' in (REPO / '.ci' / 'run').read_text()


@pytest.mark.ros
def test_the_example_script_passes(monkeypatch):
    pytest.importorskip('rclpy')
    monkeypatch.setattr(sys, 'argv', ['example'])
    namespace = runpy.run_path(str(REPO / 'examples' / 'heavier_motor_raises_tire_load.py'))
    assert namespace['main']() == 0
