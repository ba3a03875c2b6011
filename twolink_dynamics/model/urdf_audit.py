"""
Physical consistency of every link of a URDF (pseudo-inertia matrices, (2.27)).

Each link with mass is checked as :func:`.inertia_audit.audit_pseudo_inertia` checks the
paper's links: positive mass and a positive semidefinite pseudo-inertia matrix, i.e. the
triangle inequality of the principal moments about the centre of mass.  Links without
``<inertial>``, or with mass 0 and zero inertia (the UR5's ``base``, ``ee_link``, ``tool0``),
are frames, not errors.

The inertias come from Pinocchio's model of the URDF.  Pinocchio merges a link hung on a
fixed joint into the body of the joint that moves it and keeps the link's own inertia on the
fixed joint's frame; a link moved by a joint is that joint's body minus those merged links.
"""

import math
import os
from typing import List, Tuple

import numpy as np
import pinocchio as pin

from .inertia_audit import audit_pseudo_inertia, AuditResult, pseudo_inertia
from .urdf_model import check_urdf_tree, RobotDescriptionError

__all__ = ['audit_urdf', 'link_inertias']


def _urdf_text(path_or_text: str) -> Tuple[str, str]:
    if path_or_text.lstrip().startswith('<'):
        return path_or_text, 'robot_description'
    with open(path_or_text, 'r', encoding='utf-8') as stream:
        return stream.read(), f'URDF file {os.fspath(path_or_text)!r}'


def link_inertias(model: 'pin.Model') -> List[Tuple[str, 'pin.Inertia']]:
    """Return ``(link name, inertia in the link frame)`` for every link of a URDF model."""
    frames = model.frames
    merged = {}                 # joint -> sum of the fixed-joint links merged into its body
    for frame in frames:
        if frame.type == pin.FrameType.FIXED_JOINT:
            merged.setdefault(frame.parentJoint, []).append(frame.placement.act(frame.inertia))
    out = []
    for index, frame in enumerate(frames):
        if frame.type != pin.FrameType.BODY:
            continue
        previous = frames[frame.parentFrame]
        if frame.parentFrame == 0 or index == frame.parentFrame:
            own = frame.inertia                             # the root link
        elif previous.type == pin.FrameType.FIXED_JOINT:
            own = previous.inertia
        else:                                               # moved by a joint
            params = model.inertias[frame.parentJoint].toDynamicParameters()
            for part in merged.get(frame.parentJoint, []):
                params = params - part.toDynamicParameters()
            own = pin.Inertia.FromDynamicParameters(params)
        out.append((frame.name, own))
    return out


def _is_frame(inertia: 'pin.Inertia', mass_scale: float, inertia_scale: float) -> bool:
    return (abs(inertia.mass) <= 1e-12 * mass_scale
            and float(np.max(np.abs(inertia.inertia))) <= 1e-12 * inertia_scale)


def audit_urdf(path_or_text: str) -> AuditResult:
    """
    Check that every link of a URDF (a path, or the URDF text) is a physically possible body.

    Returns :class:`.inertia_audit.AuditResult`: ``ok``, ``findings`` (one sentence per
    failure naming the link, empty when ok), ``notes`` (frames and valid links) and
    ``links`` (the audits of the links with mass).  Never raises for bad numbers; an
    unreadable description is a finding.
    """
    try:
        text, source = _urdf_text(path_or_text)
        check_urdf_tree(text, source)
        model = pin.buildModelFromXML(text)
    except (OSError, UnicodeDecodeError) as exc:
        return AuditResult(False, [f'cannot read URDF file {path_or_text!r}: {exc}'])
    except RobotDescriptionError as exc:
        return AuditResult(False, [str(exc)])
    except (ValueError, RuntimeError) as exc:
        return AuditResult(False, [f'{source}: Pinocchio cannot read the URDF: '
                                   f'{" ".join(str(exc).split())}'])
    inertias = link_inertias(model)
    mass_scale = max([abs(i.mass) for _, i in inertias] + [1e-300])
    inertia_scale = max([float(np.max(np.abs(i.inertia))) for _, i in inertias] + [1e-300])
    findings, notes, links = [], [], []
    for name, inertia in inertias:
        values = np.concatenate([[inertia.mass], inertia.lever, inertia.inertia.ravel()])
        if not np.all(np.isfinite(values)):
            findings.append(f'link {name!r}: the inertial parameters are not finite')
            continue
        if _is_frame(inertia, mass_scale, inertia_scale):
            notes.append(f'link {name!r}: no mass, a frame')
            continue
        rotational = np.asarray(inertia.inertia, dtype=float)
        about_com = 0.5 * np.trace(rotational) * np.eye(3) - rotational
        com = np.asarray(inertia.lever, dtype=float)
        matrix = pseudo_inertia(inertia.mass, com, about_com + inertia.mass * np.outer(com, com))
        audit = audit_pseudo_inertia(matrix, f'link {name!r}')
        links.append(audit)
        findings.extend(audit.findings)
        if audit.ok:
            notes.append(f'link {name!r}: valid body, mass {inertia.mass:.6g} kg')
    if not math.isfinite(mass_scale):
        findings.append('the URDF holds a non-finite mass')
    return AuditResult(not findings, findings, notes, tuple(links))
