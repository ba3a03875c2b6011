"""The nodes' parameter descriptions (parameters/*.yaml): validators, refusals, the docs."""

import pytest

from twolink_dynamics.parameter_schema import (
    _spec, described_nodes, node_schema, ParameterSpec, SchemaError)
from twolink_dynamics.tools import parameter_docs


def spec(kind, validation, default=None):
    """Return a described parameter of ``kind`` with ``validation``."""
    return ParameterSpec('p', kind, default, 'text', validation)


@pytest.mark.parametrize('kind, validation, good, bad, says', [
    ('string', {'one_of<>': [['a', 'b']]}, 'a', 'c', "one of ['a', 'b']"),
    ('string', {'not_empty<>': None}, 'x', '', 'must not be empty'),
    ('string_array', {'not_empty<>': None}, ['x'], ['x', ''], 'empty value'),
    ('string_array', {'unique<>': None}, ['a', 'b'], ['a', 'a'], 'distinct'),
    ('double_array', {'fixed_size<>': [3]}, [0.0, 0.0, -9.8], [0.0, 9.8], 'exactly 3'),
    ('double_array', {'lower_element_bounds<>': [0.0]}, [0.0, float('inf')], [1.0, -1.0],
     '>= 0.0'),
    ('double', {}, 1.0, float('nan'), 'finite'),
])
def test_each_validator_passes_good_values_and_names_the_rule_for_bad_ones(
        kind, validation, good, bad, says):
    """A validator accepts the good value and names its rule for the bad one."""
    rule = spec(kind, validation)
    assert rule.problem(good) is None
    assert says in rule.problem(bad)


@pytest.mark.parametrize('entry', [
    {'type': 'float', 'description': 'x'},
    {'type': 'int', 'description': 'x', 'validation': {'positive<>': None}},
    {'type': 'int', 'description': 'x', 'default': 1},
    {'type': 'int'},
    {'type': 'string', 'description': 'x', 'default_value': 'c',
     'validation': {'one_of<>': [['a', 'b']]}},
])
def test_a_malformed_description_is_refused(entry):
    """An unknown type or validator, a misspelt key, no description, a bad default."""
    with pytest.raises(SchemaError):
        _spec('p', entry, 'test')


@pytest.mark.parametrize('node_name', described_nodes())
def test_every_description_loads_with_valid_defaults(node_name):
    """Each file loads, and every default passes its own rules."""
    # test_parameter_sources checks the names against the running nodes.
    specs = node_schema(node_name)
    assert specs and all(s.description for s in specs.values())
    assert all(s.problem(s.default) is None for s in specs.values() if s.default not in ('', ['']))


def test_the_parameter_docs_are_written_from_the_descriptions():
    """docs/parameters.md is what parameter_docs writes from the files."""
    assert parameter_docs.main(['--check']) == 0, (
        'docs/parameters.md is out of date: python -m twolink_dynamics.tools.parameter_docs')
