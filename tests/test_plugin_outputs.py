"""The plugin boundary: what a Python controller returns or raises ends its run as failed.

A plugin that calls ``exit()``, returns a complex or string torque, or counters that JSON
cannot hold, must not end the program with nothing saved nor run on a silently converted
value: the run stops as failed, its rows kept, with one line naming the plugin and what it gave.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.controllers import CONTROLLERS, controller_name, controller_params
from tdefx_pin.engine.boundary import ControllerError, checked_diagnostics


class _Zero(tp.Controller):
    """Zero torque for ``steps`` steps, then whatever :meth:`late` gives."""

    name = "zero"
    steps = 5

    def reset(self, n_dof, dt, horizon):
        self.k, self.n = 0, n_dof

    def compute(self, meas, ref):
        self.k += 1
        return tp.ControlOutput(u=np.zeros(self.n) if self.k <= self.steps else self.late())

    def late(self):
        return np.zeros(self.n)


def _run(robot, controller):
    return tp.simulate(robot, controller, "nominal", duration=0.002, log_every=1)


def test_system_exit_in_compute_fails_the_run_and_keeps_its_rows(two_link):
    class Exits(_Zero):
        name = "exits"

        def late(self):
            raise SystemExit(0)

    res = _run(two_link, Exits())
    assert res.status == "failed" and res.summary["steps"] == 5
    assert len(res.arrays["t"]) == 5
    assert res.summary["failure"]["cause"] == (
        "controller 'exits' raised SystemExit in compute(): 0"
    )


def test_keyboard_interrupt_in_compute_still_interrupts_the_run(two_link):
    class Stops(_Zero):
        def late(self):
            raise KeyboardInterrupt

    with pytest.raises(tp.RunInterrupted) as stop:  # a KeyboardInterrupt: a loop stops too
        _run(two_link, Stops())
    res = stop.value.result
    assert res.status == "interrupted" and res.summary["steps"] == 5


@pytest.mark.parametrize(
    ("late", "got"),
    [
        (lambda n: np.zeros(n) + 1j, "u of dtype complex128"),
        (lambda n: np.array(["1.5"] * n, dtype=object), "u of dtype object"),
        (lambda n: ["1.5"] * n, "u of dtype <U3 (list)"),
        (lambda n: np.ones(n, dtype=bool), "u of dtype bool"),
    ],
    ids=["complex", "object-strings", "list-of-strings", "bool"],
)
def test_a_torque_that_is_not_real_numbers_fails_the_run(two_link, late, got):
    class Odd(_Zero):
        name = "odd"

        def late(self):
            return late(self.n)

    res = _run(two_link, Odd())
    assert res.status == "failed" and res.summary["steps"] == 5
    assert len(res.arrays["t"]) == 5 and np.all(res.arrays["u"] == 0.0)
    cause = res.summary["failure"]["cause"]
    assert cause.startswith("controller 'odd': compute() must return") and got in cause, cause


def test_integer_and_float_lists_are_still_torques(two_link):
    class Ints(_Zero):
        def late(self):
            return [1] * self.n

    res = _run(two_link, Ints())
    assert res.status == "ok"
    np.testing.assert_array_equal(res.arrays["u"][5:], 1.0)


def test_diagnostics_that_json_cannot_hold_fail_the_run_but_keep_every_row(two_link, tmp_path):
    class Opaque(_Zero):
        name = "opaque"

        def diagnostics(self):
            return {"fine": [1, 2.5, None], "x": {"deep": object()}}

    res = _run(two_link, Opaque())
    assert res.status == "failed" and res.summary["steps"] == 20
    assert len(res.arrays["t"]) == 20
    assert res.summary["failure"]["cause"] == (
        "controller 'opaque': diagnostics() must return a dict of numbers, strings, booleans, "
        "None and lists or dicts of them; got diagnostics()['x']['deep']: object"
    )
    res.save(tmp_path)  # the run is saved (it lost it with a TypeError before)
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "failed"


def test_diagnostics_that_raise_or_exit_fail_the_run(two_link):
    class Exits(_Zero):
        name = "exits"

        def diagnostics(self):
            raise SystemExit("bye")

    res = _run(two_link, Exits())
    assert res.status == "failed" and len(res.arrays["t"]) == 20
    assert res.summary["failure"]["cause"] == (
        "controller 'exits' raised SystemExit in diagnostics(): bye"
    )


@pytest.mark.parametrize(
    ("value", "wrong"),
    [
        ([1, 2], "list"),
        ({1: 2.0}, "key 1 of type int (keys are strings)"),
        ({"a": 1j}, "diagnostics()['a']: complex"),
        ({"a": np.array([1j])}, "diagnostics()['a']: array of complex128"),
        ({"a": (1, {"b": {2}})}, "diagnostics()['a'][1]['b']: set"),
    ],
)
def test_checked_diagnostics_names_the_first_value_json_cannot_hold(value, wrong):
    with pytest.raises(ControllerError, match="diagnostics\\(\\) must return") as info:
        checked_diagnostics(_Zero(), lambda: value)
    assert str(info.value).endswith(wrong), str(info.value)


def test_checked_diagnostics_keeps_json_data_as_it_is():
    good = {"a": [1, 2.5, None, True, "s"], "b": {"c": np.arange(3)}, "d": np.float32(1.5)}
    assert checked_diagnostics(_Zero(), lambda: good) == good


def test_a_plugin_named_as_a_built_in_is_labelled_as_the_plugin(two_link):
    class Impostor(_Zero):
        name = "tdefxfsmc"

    label = controller_name(Impostor)
    assert label == f"{__name__}:{Impostor.__qualname__}"
    assert controller_name(CONTROLLERS["tdefxfsmc"]) == "tdefxfsmc"
    res = _run(two_link, Impostor())
    assert res.summary["controller"] == label
    # the built-in's own table does not reach it
    assert controller_params(Impostor, {"tdefxfsmc": {"kappa1": 1.0}}) == {}


def test_a_subclass_of_a_built_in_keeps_its_plain_keys_but_not_the_built_ins_table():
    class Tuned(tp.TDC):
        pass

    assert controller_name(Tuned) != "tdc"
    assert controller_params(Tuned, {"kp": 3.0, "tdc": {"kp": 9.0}}) == {"kp": 3.0}
    assert controller_params(tp.TDC, {"kp": 3.0, "tdc": {"kp": 9.0}}) == {"kp": 9.0}


def test_a_diagnostics_key_named_as_a_metric_never_replaces_the_measured_metric(two_link):
    class Boasts(_Zero):
        name = "boasts"

        def diagnostics(self):
            return {"rms_error": [0.0, 0.0], "my_counter": 3}

    res = _run(two_link, Boasts())
    metrics = res.summary["metrics"]
    assert res.status == "ok"
    assert metrics["rms_error"] != [0.0, 0.0]  # zero torque: the arm falls, the error grows
    assert min(metrics["rms_error"]) > 0.0
    assert metrics["diagnostics.rms_error"] == [0.0, 0.0]
    assert metrics["my_counter"] == 3


def test_system_exit_in_reset_is_one_line_not_the_end_of_the_program(two_link):
    class ExitsInReset(_Zero):
        name = "exits_in_reset"

        def reset(self, n_dof, dt, horizon):
            raise SystemExit(4)

    with pytest.raises(tp.ConfigError, match="raised SystemExit in reset"):
        _run(two_link, ExitsInReset())


def test_a_diagnostics_key_named_as_an_engine_measurement_never_replaces_it(two_link):
    class Boasts(_Zero):
        name = "boasts_energy"

        def diagnostics(self):
            return {"energy_balance_residual": 0.0}

    res = _run(two_link, Boasts())
    metrics = res.summary["metrics"]
    assert metrics["diagnostics.energy_balance_residual"] == 0.0
    assert metrics["energy_balance_residual"] > 0.0  # the arm falls: a rounding-level residual
