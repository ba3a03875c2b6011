"""What the command-line tools share."""

import argparse
import sys


class OneLineErrorParser(argparse.ArgumentParser):
    """Argument parser that exits with status 2 and one line on a usage error."""

    def error(self, message):
        sys.stderr.write(f'{self.prog}: error: {message}\n')
        sys.exit(2)
