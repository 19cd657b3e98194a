"""The controller's input and output types: what a user's own simulator relies on."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from tmdc_console.core.types import Command, Diagnostics, Estimate
from tmdc_console.plants.base import TruthState

ZERO3 = np.zeros(3)
REQUIRED = {"t": 0.0, "p": ZERO3, "v": ZERO3, "a": ZERO3, "quat": np.array([1.0, 0, 0, 0]), "omega": ZERO3}


@pytest.mark.parametrize("cls", [Estimate, Diagnostics, Command, TruthState])
def test_the_written_out_constructors_take_exactly_the_declared_fields(cls) -> None:
    # these classes write their own __init__ (speed); it must stay the dataclass's own
    params = inspect.signature(cls.__init__).parameters
    fields = dataclasses.fields(cls)
    assert list(params)[1:] == [f.name for f in fields]
    required = {f.name: REQUIRED.get(f.name) for f in fields if params[f.name].default is inspect.Parameter.empty}
    made = cls(**required)
    for f in fields:
        if f.default is not dataclasses.MISSING:
            assert params[f.name].default == f.default
        elif f.default_factory is not dataclasses.MISSING:
            assert np.array_equal(getattr(made, f.name), f.default_factory())
        else:
            assert f.name in required
    with pytest.raises(dataclasses.FrozenInstanceError):
        made.t = 1.0


def test_an_estimate_owns_float_arrays_and_stays_frozen() -> None:
    mine = np.array([1.0, 2.0, 3.0])
    est = Estimate(t=0.5, p=mine, v=(1, 2, 3), omega=[0.1, 0.2, 0.3])
    mine[0] = 9.0
    assert est.p.tolist() == [1.0, 2.0, 3.0]  # a copy: the caller may keep mutating its own
    assert est.v.dtype == np.float64 and est.v.shape == (3,) and est.a.tolist() == [0.0, 0.0, 0.0]
    assert Estimate(t=0.0).p is not Estimate(t=0.0).p
    with pytest.raises(dataclasses.FrozenInstanceError):
        est.t = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        Estimate(t=0.0, p=(1.0, 2.0))
    assert dataclasses.replace(est, yaw=0.3).yaw == 0.3 and dataclasses.replace(est, yaw=0.3).p.tolist() == [1.0, 2.0, 3.0]
