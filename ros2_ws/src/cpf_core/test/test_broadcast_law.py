"""broadcast_mission's law override (launch.sh --law, the mission node's ``law``, ClosedLoop's
``law``): it replaces load_control.law only, and a bad law is refused with the key named."""
import dataclasses

import pytest

from cpf_core.load_control import LoadControlError
from cpf_core.mission import broadcast_mission
from cpf_core.scenario import load_scenario


def test_the_law_override_replaces_the_law_and_nothing_else():
    scn = load_scenario()
    assert scn.load_control.law == 'paper'
    spec, tilt = broadcast_mission(scn), broadcast_mission(scn, law='tilt')
    assert tilt.load_control == dataclasses.replace(spec.load_control, law='tilt')
    assert broadcast_mission(scn, law='').load_control == spec.load_control
    assert dataclasses.replace(tilt, load_control=spec.load_control).same_content(spec)
    assert not tilt.same_content(spec)


def test_a_bad_law_is_refused_with_its_key():
    with pytest.raises(LoadControlError, match=r'^load_control\.law: must be one of paper, tilt'):
        broadcast_mission(load_scenario(), law='pid')
