"""
Whether a bag holds a whole run: the ``custom_data`` marks and the one line tools show.

A recorder of this package writes ``twolink_dynamics.complete`` into the bag's
``custom_data`` (rosbag2 metadata.yaml): ``"false"`` with a reason from the moment the bag is
opened, then ``"true"``, ``"false"`` or ``"unknown"`` when it closes the bag.  A bag without
the key (a ``ros2 bag record`` bag, or one written by hand) says nothing either way.  No ROS
import.
"""

from pathlib import Path

import yaml

__all__ = ['COMPLETE_KEY', 'REASON_KEY', 'bag_custom_data', 'completeness', 'incomplete_marks',
           'partial_line', 'verdict_marks']

#: custom_data key: "true", "false" or "unknown".
COMPLETE_KEY = 'twolink_dynamics.complete'
#: custom_data key: why the bag is not complete ('' when it is).
REASON_KEY = 'twolink_dynamics.incomplete_reason'

#: The reason a bag carries until its recorder closes it.
NOT_CLOSED = ('the recorder never closed the bag (it was killed, or is still recording); '
              'the recording may stop anywhere')

_VERDICTS = ('true', 'false', 'unknown')


def incomplete_marks(reason=NOT_CLOSED):
    """Return the custom_data entries of a bag that is not (yet) known to be complete."""
    return {COMPLETE_KEY: 'false', REASON_KEY: reason}


def verdict_marks(complete, reason=''):
    """Return the custom_data entries for ``complete`` ('true', 'false' or 'unknown')."""
    if complete not in _VERDICTS:
        raise ValueError(f'complete must be one of {_VERDICTS}, got {complete!r}')
    return {COMPLETE_KEY: complete, REASON_KEY: '' if complete == 'true' else str(reason)}


def completeness(custom_data):
    """Return ``(complete, reason)`` of a bag's custom_data; complete is None if unmarked."""
    custom_data = custom_data or {}
    complete = custom_data.get(COMPLETE_KEY)
    if complete is None:
        return None, ''
    return str(complete).strip().lower(), str(custom_data.get(REASON_KEY, ''))


def partial_line(custom_data):
    """Return the one line tools print for a partial bag, or None for any other bag."""
    complete, reason = completeness(custom_data)
    if complete != 'false':
        return None
    return f'bag is PARTIAL: {reason or "the recording was cut short"}'


def bag_custom_data(bag_dir):
    """
    Return the custom_data of the bag directory ``bag_dir`` from its metadata.yaml alone.

    This works also for a bag whose storage file was never finished (read before repair);
    ``{}`` when there is no readable metadata.yaml.
    """
    try:
        text = (Path(bag_dir) / 'metadata.yaml').read_text(encoding='utf-8')
        info = yaml.safe_load(text)['rosbag2_bagfile_information']
        custom = info.get('custom_data') or {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError,
            AttributeError):
        return {}
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}
