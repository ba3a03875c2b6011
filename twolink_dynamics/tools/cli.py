"""What the command-line tools share."""

import argparse
import sys
from typing import Callable


class OneLineErrorParser(argparse.ArgumentParser):
    """Argument parser that exits with status 2 and one line on a usage error."""

    def error(self, message):
        sys.stderr.write(f'{self.prog}: error: {message}\n')
        sys.exit(2)


def add_dpi_option(parser: argparse.ArgumentParser, default: int):
    """Add ``--dpi`` (the figures' resolution, > 0) to a figure tool's ``parser``."""
    parser.add_argument('--dpi', type=int, default=default,
                        help=f'resolution (default {default})')


def checked_dpi(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Return ``args.dpi``, or end with a usage error when it is not > 0."""
    if args.dpi <= 0:
        parser.error('--dpi must be > 0')
    return args.dpi


def exit_status(prog: str, action: Callable[[], object], errors=(OSError,)) -> int:
    """Run ``action``; return 0, or 2 after one line on stderr for one of ``errors``."""
    try:
        action()
    except errors as exc:
        sys.stderr.write(f'{prog}: {exc}\n')
        return 2
    return 0
