"""
parameter_docs: write docs/parameters.md, the nodes' parameter tables, from parameters/*.yaml.

``python -m twolink_dynamics.tools.parameter_docs [--output docs/parameters.md] [--check]``.
With ``--check`` it writes nothing and exits 1 when the file differs from the descriptions.
"""

import argparse
import math
import os
import sys
from typing import Optional, Sequence

from ..parameter_schema import described_nodes, node_schema, ParameterSpec

DEFAULT_OUTPUT = os.path.join('docs', 'parameters.md')
HEADER = """# Parameters of every node

Written by `python -m twolink_dynamics.tools.parameter_docs` from the nodes' parameter
descriptions in `twolink_dynamics/parameters/` (generate_parameter_library's layout); the
nodes declare and validate their parameters from the same files. A value of a wrong type,
out of its range or breaking a rule makes the node refuse to start (exit 2) with one line
that names the parameter and where the value came from. What the parameters do together:
[nodes.md](nodes.md).
"""


def _value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float) and math.isinf(value):
        return '.inf' if value > 0 else '-.inf'
    if isinstance(value, list):
        return '[' + ', '.join(_value(v) for v in value) + ']'
    if isinstance(value, str):
        return f"'{value}'" if not value else value
    return repr(value)


def _rules(spec: ParameterSpec) -> str:
    rules = spec.validation
    parts = []
    if 'bounds<>' in rules:
        low, high = rules['bounds<>']
        parts.append(f'{_value(low)} to {_value(high)}')
    if 'one_of<>' in rules:
        parts.append('one of ' + ', '.join(f'`{v}`' for v in rules['one_of<>'][0]))
    if 'fixed_size<>' in rules:
        parts.append(f'{rules["fixed_size<>"][0]} values')
    if 'lower_element_bounds<>' in rules:
        parts.append(f'each >= {_value(rules["lower_element_bounds<>"][0])}')
    if 'unique<>' in rules:
        parts.append('distinct')
    if 'not_empty<>' in rules:
        parts.append('not empty')
    return '; '.join(parts)


def parameter_tables() -> str:
    """Return docs/parameters.md: one table per node, in the files' order."""
    lines = [HEADER]
    for node in described_nodes():
        lines += [f'## {node}', '', '| name | type | default | rule | description |',
                  '|---|---|---|---|---|']
        for spec in node_schema(node).values():
            default = 'unset' if spec.default is None else f'`{_value(spec.default)}`'
            description = spec.description.replace('|', '\\|')
            lines.append(f'| `{spec.name}` | {spec.kind} | {default} | {_rules(spec)} | '
                         f'{description} |')
        lines.append('')
    return '\n'.join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Write (or with --check, compare) the parameter tables; return the exit status."""
    parser = argparse.ArgumentParser(prog='parameter_docs', description=__doc__.split('\n')[1])
    parser.add_argument('--output', default=DEFAULT_OUTPUT)
    parser.add_argument('--check', action='store_true',
                        help='exit 1 if the file is not what the descriptions give')
    args = parser.parse_args(argv)
    text = parameter_tables()
    if args.check:
        try:
            with open(args.output, 'r', encoding='utf-8') as stream:
                current = stream.read()
        except OSError as exc:
            print(f'parameter_docs: cannot read {args.output}: {exc.strerror}', file=sys.stderr)
            return 1
        if current != text:
            print(f'parameter_docs: {args.output} is out of date; run python -m '
                  'twolink_dynamics.tools.parameter_docs', file=sys.stderr)
            return 1
        return 0
    with open(args.output, 'w', encoding='utf-8') as stream:
        stream.write(text)
    print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
