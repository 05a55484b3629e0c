"""Which fields of each lss_msgs message and request are authenticated, and how (see :mod:`lss_core.auth`).

:func:`sign` sets a message's ``mac`` field, :func:`authentic` checks it.
Each kind lists every field that can change the run; the header stamp is
left out (it is derived from the step).
"""

from __future__ import annotations

import numpy as np
from lss_msgs.msg import AssemblyState, ControlCommand, PlantStep, StepAck, SubstructureMeasurement
from lss_msgs.srv import AppendSubstructure, ManagerControl, SwitchControlLaw

from lss_core.auth import Signer


def _state_fields(m):
    subs = [
        (int(s.index), s.type_name, [int(j) for j in s.neighbours], float(s.x_offset), float(s.attached_at))
        for s in m.substructures
    ]
    return (int(m.stage), m.plan, bool(m.finished), float(m.stage_started_at), subs)


#: message class -> (kind, fields of a message)
FIELDS = {
    ControlCommand: ("command", lambda m: (int(m.substructure), int(m.step), float(m.u), m.law)),
    SubstructureMeasurement: (
        "measurement",
        lambda m: (
            int(m.stage),
            int(m.substructure),
            int(m.step),
            float(m.y),
            float(m.ydot),
            float(m.tip_z),
            float(m.tip_zdot),
        ),
    ),
    StepAck: ("step_ack", lambda m: (int(m.step), bool(m.finish))),
    PlantStep: (
        "plant_step",
        lambda m: (int(m.step), int(m.stage), list(m.y), list(m.ydot), list(m.tip_z), list(m.u_applied)),
    ),
    AssemblyState: ("assembly_state", _state_fields),
    AppendSubstructure.Request: ("append_substructure", lambda m: (m.type_name,)),
    ManagerControl.Request: ("control", lambda m: (m.command,)),
    SwitchControlLaw.Request: (
        "switch_law",
        lambda m: (
            int(m.substructure),
            m.law,
            list(m.param_names),
            [float(v) for v in m.param_values],
            int(m.strictness),
            int(m.at_step),
        ),
    ),
}


def sign(signer: Signer, msg):
    """Set ``msg.mac`` (zeros when the run is unauthenticated); returns ``msg``."""
    kind, fields = FIELDS[type(msg)]
    msg.mac = np.frombuffer(signer.mac(kind, *fields(msg)), dtype=np.uint8)
    return msg


def authentic(signer: Signer, msg) -> bool:
    """Whether ``msg.mac`` is the run's MAC of the message (always true when the run is unauthenticated)."""
    if not signer.enabled:
        return True
    kind, fields = FIELDS[type(msg)]
    return signer.verify(np.asarray(msg.mac, dtype=np.uint8).tobytes(), kind, *fields(msg))


def command_authentic(signer: Signer, command) -> bool:
    """The check of :func:`authentic` on a raw-decoded command (:class:`lss_ros.cdr.Command`)."""
    if not signer.enabled:
        return True
    kind, _ = FIELDS[ControlCommand]
    return signer.verify(command.mac, kind, int(command.substructure), int(command.step), float(command.u), command.law)


def node_signer(logger=None) -> Signer:
    """The signer of a node process, from ``$LSS_RUN_KEY_FILE`` (ValueError on an unreadable key file)."""
    from lss_core.auth import KEY_FILE_ENV, RunKey

    signer = Signer(RunKey.from_environment())
    if logger is not None and not signer.enabled:
        logger.warning(f"{KEY_FILE_ENV} is not set: this run is not authenticated (any peer can set a force)")
    return signer
