"""Tables show NaN, not 0, for the outputs a law does not give (Ψ̂ without TDE, S without SMC)."""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp

pytest.importorskip("pandas")
pytest.importorskip("xarray")


@pytest.fixture(scope="module")
def cmp() -> tp.Comparison:
    robot = tp.load_robot("two_link")
    return tp.compare(robot, [tp.TDEFxFSMC(), tp.TDC(), tp.CTC()], "nominal", duration=0.02)


def test_the_files_hold_zeros_and_say_which_outputs_are_real(cmp: tp.Comparison) -> None:
    ctc, tdc = cmp.results["ctc"], cmp.results["tdc"]
    assert ctc.summary["controller_provides"] == {"psi_hat": False, "s": False}
    assert tdc.summary["controller_provides"] == {"psi_hat": True, "s": False}
    assert not ctc.arrays["psi_hat"].any() and not tdc.arrays["s"].any()  # no NaN in a file


def test_a_law_without_an_estimate_has_nan_psi_hat_in_its_tables(cmp: tp.Comparison) -> None:
    ctc, tdc = cmp.results["ctc"], cmp.results["tdc"]
    df = ctc.to_dataframe()
    assert df["psi_hat.joint1"].isna().all() and df["s.joint2"].isna().all()
    assert np.array_equal(df["u.joint1"].to_numpy(), ctc.arrays["u"][:, 0])  # the rest as logged
    ds = tdc.to_xarray()
    assert ds.s.isnull().all() and not ds.psi_hat.isnull().any()
    assert np.array_equal(ds.psi_hat.values, tdc.arrays["psi_hat"])


def test_a_comparison_dataset_has_nan_where_a_law_gives_nothing(cmp: tp.Comparison) -> None:
    ds = cmp.to_xarray()
    psi_hat = ds.psi_hat.sel(joint="joint1")
    assert psi_hat.sel(controller="ctc").isnull().all()
    assert not psi_hat.sel(controller="tdefxfsmc").isnull().any()
    assert (
        ds.s.sel(controller="tdc").isnull().all()
        and not ds.s.sel(controller="tdefxfsmc").isnull().any()
    )
    # the maximum TDE error of each law is NaN where there is no estimate, never |Ψ|
    err = abs(ds.psi - ds.psi_hat).max("t")
    assert err.sel(controller="ctc").isnull().all() and (err.sel(controller="tdc") > 0).all()
