"""``simulate(reference=...)`` takes what a run can record; anything else is one clear line."""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.references import SinusoidReference


class _Circle:
    """A reference of the user's own: ``sample(t)`` as the package's return it."""

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (np.array([np.sin(t), np.cos(t)]), np.array([np.cos(t), -np.sin(t)]),
                np.array([-np.sin(t), -np.cos(t)]))  # fmt: skip


@pytest.fixture(scope="module")
def robot() -> tp.Robot:
    return tp.load_robot("two_link")


@pytest.mark.parametrize(
    ("reference", "says"),
    [(_Circle(), "a reference of your own is not supported"), (5, "got int 5")],
)
def test_a_reference_a_run_cannot_record_is_refused(robot: tp.Robot, reference, says) -> None:
    with pytest.raises(ConfigError) as err:
        tp.simulate(robot, tp.TDC(), reference=reference, duration=0.01)
    message = str(err.value)
    assert says in message and "tdefx_pin.ExponentialReference(...)" in message
    assert "\n" not in message


def test_the_package_references_and_kinds_run(robot: tp.Robot) -> None:
    sinusoid = SinusoidReference(np.array([0.1, 0.2]), np.array([0.3, 0.1]), np.array([1.0, 2.0]),
                                 np.zeros(2))  # fmt: skip
    by_object = tp.simulate(robot, tp.TDC(), "nominal", reference=sinusoid, duration=0.01)
    assert by_object.summary["status"] == "ok"
    by_kind = tp.simulate(robot, tp.TDC(), "nominal", reference="sinusoid", duration=0.01)
    assert by_kind.summary["status"] == "ok"
