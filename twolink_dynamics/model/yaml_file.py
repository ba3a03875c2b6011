"""The package's YAML files: floats as rcl reads them (YAML 1.2), and one-line errors."""

import re

import yaml


class Yaml12FloatLoader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e-5`` (no dot) as a float, as rcl's parser does."""


Yaml12FloatLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$'),
    list('-+0123456789.'))


def read_yaml_file(path: str, what: str, error: type = ValueError):
    """Return the document in ``path``; ``error`` in one line naming ``what`` if it cannot."""
    try:
        with open(path, 'r', encoding='utf-8') as stream:
            return yaml.load(stream, Loader=Yaml12FloatLoader)
    except OSError as exc:
        raise error(f'{what} {path!r} cannot be read: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        where = getattr(exc, 'problem_mark', None)
        line = f' (line {where.line + 1})' if where is not None else ''
        raise error(f'{what} {path!r} is not valid YAML{line}: '
                    f'{getattr(exc, "problem", None) or exc}') from None
