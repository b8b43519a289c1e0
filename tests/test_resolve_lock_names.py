"""``resolve_spec(lock=...)`` takes joint names as ``load_robot`` does: one name alone is one."""

from __future__ import annotations

import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError


def test_a_lone_name_is_one_joint() -> None:
    spec = tp.resolve_spec("two_link", lock="joint1")
    assert spec.robot.lock == ("joint1",)
    assert tp.resolve_spec("two_link", lock=["joint1"]).robot.lock == ("joint1",)
    assert tp.load_robot("two_link", lock="joint1").nv == 1  # the same rule


@pytest.mark.parametrize("lock", [5, [5], ("joint1", None), {"joint1": 0.0}])
def test_what_is_not_joint_names_is_one_line(lock: object) -> None:
    with pytest.raises(ConfigError, match=r"lock= takes joint names") as err:
        tp.resolve_spec("two_link", lock=lock)  # type: ignore[arg-type]
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("sets", [[5], ["alpha=0.5", 3]])
def test_sets_of_what_is_not_text_is_one_line(sets: object) -> None:
    with pytest.raises(tp.TdefxError) as err:
        tp.resolve_spec("two_link", sets=sets)  # type: ignore[arg-type]
    assert "\n" not in str(err.value) and "sets" in str(err.value)
