"""The plan hash an assembly state carries is covered by its MAC: a forger cannot announce another plan."""

from lss_msgs.msg import AssemblyState

from lss_core.auth import RunKey, Signer
from lss_ros import message_auth
from lss_ros.message_layouts import layout_of


def test_the_assembly_states_mac_covers_its_plan_hash():
    assert ("plan_hash", "string") in layout_of(AssemblyState).fields
    signer = Signer(RunKey.generate())
    state = message_auth.sign(signer, AssemblyState(stage=2, plan="c5", plan_hash="ab" * 32))
    assert message_auth.authentic(signer, state)
    state.plan_hash = "cd" * 32
    assert not message_auth.authentic(signer, state)
