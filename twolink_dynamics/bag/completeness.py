"""
Whether a bag holds a whole run: the ``custom_data`` marks and the one line tools show.

A recorder of this package writes ``twolink_dynamics.complete`` into ``custom_data``:
``"false"`` with a reason from the moment it opens the bag, then ``"true"``, ``"false"`` or
``"unknown"`` when it closes it.  A bag without the key says nothing either way.
"""

import os
from typing import Mapping, Optional

from .writer import read_metadata_yaml

__all__ = ['COMPLETE_KEY', 'NOT_CLOSED', 'REASON_KEY', 'bag_custom_data', 'completeness',
           'partial_line', 'verdict_marks']

#: custom_data key: "true", "false" or "unknown".
COMPLETE_KEY = 'twolink_dynamics.complete'
#: custom_data key: why the bag is not complete ('' when it is).
REASON_KEY = 'twolink_dynamics.incomplete_reason'

#: The reason a bag carries until its recorder closes it.
NOT_CLOSED = ('the recorder never closed the bag (it was killed, or is still recording); '
              'the recording may stop anywhere')

_VERDICTS = ('true', 'false', 'unknown')


def verdict_marks(complete: str, reason: str = '') -> dict[str, str]:
    """Return the custom_data entries for ``complete`` ('true', 'false' or 'unknown')."""
    if complete not in _VERDICTS:
        raise ValueError(f'complete must be one of {_VERDICTS}, got {complete!r}')
    return {COMPLETE_KEY: complete, REASON_KEY: '' if complete == 'true' else str(reason)}


def completeness(custom_data: Optional[Mapping]) -> tuple[Optional[str], str]:
    """Return ``(complete, reason)`` of a bag's custom_data; complete is None if unmarked."""
    complete = (custom_data or {}).get(COMPLETE_KEY)
    if complete is None:
        return None, ''
    return str(complete).strip().lower(), str(custom_data.get(REASON_KEY, ''))


def partial_line(custom_data: Optional[Mapping]) -> Optional[str]:
    """Return the one line tools print for a partial bag, or None for any other bag."""
    complete, reason = completeness(custom_data)
    return f'bag is PARTIAL: {reason or "the recording was cut short"}' \
        if complete == 'false' else None


def bag_custom_data(bag_dir: os.PathLike) -> dict[str, str]:
    """Return the custom_data in ``bag_dir/metadata.yaml`` (also before repair), else ``{}``."""
    custom = read_metadata_yaml(bag_dir).get('custom_data')
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}
