"""
Which robot a bag was computed for: written by bag_recorder, read by the figures and compare.

No ROS and no matplotlib here, so ``bag_recorder`` and ``bag_tools`` import it cheaply.

The recorder writes ``custom_data`` ``twolink_dynamics.robot`` (JSON, see :func:`robot_record`):

- a URDF arm: ``{"model": "urdf", "sha256": ..., "robot_description_file": ..., "name": ...}``,
  the sha256 of the URDF file's bytes (what ``sha256sum FILE`` prints) or of the
  ``robot_description`` text (UTF-8), its absolute path and the ``<robot name>``; plus
  ``gravity`` and ``locked_positions`` when they were given (they change the torques);
- the paper's arm: ``{"model": "paper_arm", "parameters": {m1, m2, d1, a2, g,
  link1_axial_inertia, payload_mass, payload_offset_x, payload_offset_y}}`` (defaults filled).

A bag without that key (the reference bags in ``bags/``, bags of older recorders) is read
from ``twolink_dynamics.parameters``: a URDF arm when it names ``robot_description_file`` or
``robot_description`` (sha256 of the text when the text is there, else unknown), otherwise
the paper arm with the robot parameters it recorded (defaults for those it lacks).  A bag
without either key names no robot (:attr:`Robot.known` false).
"""

from dataclasses import fields
import hashlib
import json
import os
from typing import NamedTuple, Optional
import xml.etree.ElementTree as ElementTree

from ..model.robot_params import RobotParams

__all__ = ['ROBOT_KEY', 'PARAMETERS_KEY', 'Robot', 'bag_robot', 'different_robots_line',
           'paper_parameters_text', 'robot_record', 'same_robot']

ROBOT_KEY = 'twolink_dynamics.robot'
PARAMETERS_KEY = 'twolink_dynamics.parameters'
#: Paper-arm parameters that make the robot, in RobotParams' order.
PAPER_NAMES = tuple(f.name for f in fields(RobotParams))
#: URDF options that change the torques (joint_names only chooses and orders joints).
URDF_OPTIONS = ('gravity', 'locked_positions')


class Robot(NamedTuple):
    """
    The robot of one bag: ``model`` 'paper_arm', 'urdf' or None (not recorded).

    ``record`` is the dictionary described in the module docstring; ``text`` one line
    naming the robot.
    """

    model: Optional[str]
    record: dict
    text: str

    @property
    def known(self) -> bool:
        """Tell whether the bag names its robot."""
        return self.model is not None


def _sha256_and_name(data: bytes):
    try:
        name = ElementTree.fromstring(data).get('name')
    except ElementTree.ParseError:
        name = None
    return hashlib.sha256(data).hexdigest(), name


def robot_record(parameters: dict, read_file: bool = True) -> dict:
    """
    Return the robot record of a run given ``parameters`` (the recorder's run parameters).

    ``robot_description_file`` is read now (its bytes hashed; with ``read_file`` false only
    its path is kept); a file that cannot be read gives ``sha256`` None and ``error``.  A
    ``robot_description_topic`` is named, unhashed.
    """
    path = parameters.get('robot_description_file') or ''
    text = parameters.get('robot_description') or ''
    topic = parameters.get('robot_description_topic') or ''
    if not (path or text or topic):
        values = {}
        for name in PAPER_NAMES:
            value = parameters.get(name, getattr(RobotParams, name))
            values[name] = value if isinstance(value, (int, float)) else None
        return {'model': 'paper_arm', 'parameters': values}
    record = {'model': 'urdf', 'sha256': None, 'name': None}
    if path and not read_file:
        record['robot_description_file'] = path
    elif path:
        record['robot_description_file'] = os.path.abspath(path)
        try:
            with open(path, 'rb') as stream:
                record['sha256'], record['name'] = _sha256_and_name(stream.read())
        except OSError as exc:
            record['error'] = f'cannot read {path}: {exc.strerror or exc}'
    elif text:
        record['sha256'], record['name'] = _sha256_and_name(str(text).encode('utf-8'))
    else:
        record['robot_description_topic'] = topic
    for option in URDF_OPTIONS:
        value = parameters.get(option)
        try:
            values = [] if isinstance(value, str) else [float(v) for v in value or ()]
        except (TypeError, ValueError):
            values = []
        if values:
            record[option] = values
    return record


def _json_dict(text):
    try:
        value = json.loads(text)
    except (TypeError, ValueError):
        return None
    return value if isinstance(value, dict) else None


def bag_robot(custom_data: dict) -> Robot:
    """Return the :class:`Robot` a bag's ``custom_data`` names (see the module docstring)."""
    record = _json_dict(custom_data.get(ROBOT_KEY))
    if record is None or record.get('model') not in ('paper_arm', 'urdf'):
        parameters = _json_dict(custom_data.get(PARAMETERS_KEY))
        if parameters is None:
            return Robot(None, {}, 'robot not recorded in the bag')
        # Only the path is recorded there: the file may have changed since, so no hash.
        record = robot_record(parameters, read_file=False)
    return Robot(record['model'], record, _robot_text(record))


def paper_parameters_text(p: dict) -> str:
    """Return one line naming the paper-arm parameters ``p`` (or saying they are missing)."""
    names = ('m1', 'm2', 'd1', 'a2', 'g')
    if not all(isinstance(p.get(n), (int, float)) for n in names):
        return 'robot parameters not recorded in the bag'
    i1 = p.get('link1_axial_inertia') or p['m1'] * p['d1'] ** 2 / 3.0
    text = (f'm1 = {p["m1"]:g} kg, m2 = {p["m2"]:g} kg, d1 = {p["d1"]:g} m, '
            f'a2 = {p["a2"]:g} m, g = {p["g"]:g} m/s², I1 = {i1:.4g} kg m²')
    if p.get('payload_mass'):
        text += f', payload {p["payload_mass"]:g} kg'
    return text


def _robot_text(record: dict) -> str:
    if record['model'] == 'paper_arm':
        return 'paper arm: ' + paper_parameters_text(record.get('parameters') or {})
    name = f' "{record["name"]}"' if record.get('name') else ''
    source = (record.get('robot_description_file')
              or (f'topic {record["robot_description_topic"]}'
                  if record.get('robot_description_topic') else 'robot_description text'))
    digest = f'sha256 {record["sha256"][:12]}' if record.get('sha256') else 'sha256 unknown'
    options = ''.join(f', {o} {record[o]}' for o in URDF_OPTIONS if record.get(o))
    return f'URDF{name} ({digest}, {source}{options})'


def _number(value):
    """Round a float to 12 significant digits, so equal parameters compare equal."""
    return float(f'{value:.12g}') if isinstance(value, (int, float)) else value


def _paper_key(parameters: dict):
    p = {n: _number(parameters.get(n)) for n in PAPER_NAMES}
    if not p['link1_axial_inertia'] and isinstance(p['m1'], float) and \
            isinstance(p['d1'], float):
        p['link1_axial_inertia'] = _number(p['m1'] * p['d1'] ** 2 / 3.0)   # 0: m1 d1^2/3
    return tuple(p.items())


def same_robot(a: Robot, b: Robot) -> bool:
    """
    Tell whether bags of ``a`` and ``b`` may be compared as runs of one robot.

    A bag that names no robot matches any.  Paper arms match when every parameter does
    (to 12 digits; I1 = 0 is m1 d1^2/3), URDF arms when sha256 and options match; a URDF
    without a recorded sha256 matches only a URDF of the same path (or topic).
    """
    if not (a.known and b.known):
        return True
    if a.model != b.model:
        return False
    if a.model == 'paper_arm':
        return _paper_key(a.record.get('parameters') or {}) == \
            _paper_key(b.record.get('parameters') or {})
    options = [[_number(v) for v in r.get(o) or []] for r in (a.record, b.record)
               for o in URDF_OPTIONS]
    if options[:len(URDF_OPTIONS)] != options[len(URDF_OPTIONS):]:
        return False
    if a.record.get('sha256') and b.record.get('sha256'):
        return a.record['sha256'] == b.record['sha256']
    sources = [r.get('robot_description_file') or r.get('robot_description_topic')
               for r in (a.record, b.record)]
    return sources[0] is not None and \
        os.path.normpath(sources[0]) == os.path.normpath(sources[1] or '')


def different_robots_line(path_a, robot_a: Robot, path_b, robot_b: Robot) -> str:
    """Return the one line that refuses to compare bags of two robots."""
    return (f'the bags are of different robots: A {path_a} is {robot_a.text}; B {path_b} '
            f'is {robot_b.text} (pass --allow-different-robots to compare them anyway)')
