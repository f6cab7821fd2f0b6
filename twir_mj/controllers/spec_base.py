"""What every spec of a file is written in: the strict model and the strict scalars.

A spec (a controller's here, a scenario's in `twir_mj.scenario`) is a frozen pydantic model that
refuses unknown keys (`StrictModel`), with fields of strict scalars: a YAML `true` is not 1,
`"7"` is not 7 (an int is still a float), every number is finite. Strictness is per scalar, not
model-wide: a strict model would refuse a YAML list for a tuple, so tuples take `listlike`.
It lives in `controllers/`, the lowest wing that writes specs (the registry); `scenario/` builds
on it.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, Strict
from pydantic_core import PydanticCustomError

__all__ = ["StrictModel", "Finite", "PositiveFloat", "NonNegFloat", "StrictStr", "listlike"]


class StrictModel(BaseModel):
    """A frozen spec that refuses unknown keys (each one is an error naming the key)."""

    model_config = ConfigDict(extra="forbid", frozen=True)


Finite = Annotated[float, Strict(), Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Strict(), Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Strict(), Field(ge=0, allow_inf_nan=False)]
StrictStr = Annotated[str, Strict()]


def _listlike(value: Any) -> Any:
    """A fixed-length value is a list (a tuple from Python): not a set, whose order is arbitrary."""
    if not isinstance(value, (list, tuple)):
        raise PydanticCustomError("tuple_type", "Input should be a list")
    return value


listlike = BeforeValidator(_listlike)
"""Annotate a tuple with it to accept only a list or a tuple (pydantic's lax mode takes sets)."""
