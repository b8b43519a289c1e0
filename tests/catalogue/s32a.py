"""Session 32a: rotor inertia and backlash bounds per joint kind, integer settings read alike."""

from __future__ import annotations

from . import Case


def _sim(id_: str, what: str, args: tuple[str, ...], message: str, **kw: object) -> Case:
    return Case(id=f"s32a-{id_}", what=what, args=("{two_link}", "--duration", "0.01", *args),
                message=message, timeout=60, before_engine=True, **kw)  # type: ignore[arg-type]  # fmt: skip


CASES = [
    _sim("set-seed-nan", "--set seed=nan (raised ValueError with a traceback)",
         ("--set", "seed=nan"),
         "simulation setting 'seed' must be an integer >= 0 and <= 9223372036854775807, got nan"),
    _sim("seed-fraction", "--seed 1.5 (the same words as --set seed=1.5 and seed = 1.5)",
         ("--seed", "1.5"), "simulation setting 'seed' must be an integer >= 0"),
    _sim("config-seed-huge", "--config [simulation] seed = 10**30 (above what an int64 holds)",
         ("--config", "{tmp}/c.toml"), "must be an integer >= 0 and <= 9223372036854775807",
         files={"c.toml": b"[simulation]\nseed = 1000000000000000000000000000000\n"}),
    _sim("log-every-hex", "--log-every 0x10 (text that is not a decimal number)",
         ("--log-every", "0x10"), "got '0x10': write it in decimal digits"),
]  # fmt: skip
