"""The package's layers: core (pure), io, nodes, app; imports point down only.

Every import is read from the source, those inside functions included, so a
late import cannot hide an arrow against the layers.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / 'fullcar_sim'
#: Each layer and the layers below it that it may import.
LAYERS = {'core': (), 'io': ('core',), 'nodes': ('core', 'io'),
          'app': ('core', 'io', 'nodes')}
#: What a layer must not import from outside the package.
FORBIDDEN = {'core': ('rclpy',), 'io': ('rclpy',)}


def imports(path):
    """``(line, fullcar_sim layer or None, top-level module)`` of every import in ``path``."""
    layer = path.parent.name
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for alias in node.names:
                top = alias.name.split('.')[0]
                inner = alias.name.split('.')[1] if top == 'fullcar_sim' and '.' in alias.name \
                    else None
                yield node.lineno, inner, top
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                parts = (node.module or '').split('.')
                yield node.lineno, parts[1] if parts[0] == 'fullcar_sim' and len(parts) > 1 \
                    else None, parts[0]
            elif node.level == 1:
                yield node.lineno, layer, 'fullcar_sim'
            else:
                yield node.lineno, (node.module or '').split('.')[0], 'fullcar_sim'


SOURCES = sorted(p for layer in LAYERS for p in (PACKAGE / layer).glob('*.py'))


@pytest.mark.parametrize('path', SOURCES, ids=lambda p: f'{p.parent.name}/{p.name}')
def test_imports_point_down_the_layers(path):
    layer = path.parent.name
    allowed = (layer, *LAYERS[layer])
    wrong = [f'line {line}: {layer} imports {target}'
             for line, target, top in imports(path)
             if top == 'fullcar_sim' and target is not None and target not in allowed]
    wrong += [f'line {line}: {layer} imports {top}'
              for line, _, top in imports(path) if top in FORBIDDEN.get(layer, ())]
    assert wrong == []


def test_the_check_sees_a_late_import_against_the_layers(tmp_path):
    bad = tmp_path / 'io' / 'bad.py'
    bad.parent.mkdir()
    bad.write_text('def f():\n    from ..app.study import plot_cases\n    import rclpy\n')
    found = [(target, top) for _, target, top in imports(bad)]
    assert ('app', 'fullcar_sim') in found and (None, 'rclpy') in found
