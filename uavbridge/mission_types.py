"""Field types shared by the mission schema's modules (``mission.py``, ``mission_realism.py``)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, model_validator

Pos = Annotated[float, Field(allow_inf_nan=False)]
PosPositive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class _Float(_Strict):
    # YAML writes 1 for 1.0; accept ints where floats are meant (strict mode would not).
    model_config = ConfigDict(extra="forbid", strict=False, frozen=True)


class Range(_Float):
    """A closed interval ``[min, max]`` written as a two-element list."""

    min: Pos
    max: Pos

    @model_validator(mode="before")
    @classmethod
    def _from_list(cls, v: Any) -> Any:
        if isinstance(v, (list, tuple)):
            if len(v) != 2:
                raise ValueError("expected [min, max]")
            if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                raise ValueError("expected two numbers [min, max]")
            return {"min": v[0], "max": v[1]}
        if not isinstance(v, dict):
            raise ValueError("expected [min, max]")
        return v

    @model_validator(mode="after")
    def _ordered(self) -> Range:
        if self.max < self.min:
            raise ValueError(f"max ({self.max}) is below min ({self.min})")
        return self


def _number_to_range(v: Any) -> Any:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return [v, v]
    if not isinstance(v, (list, tuple, dict)):
        raise ValueError("expected a number or [min, max]")
    return v


def spread(lo: float, hi: float, lo_open: bool = False) -> Any:
    """A value drawn per episode: one number (fixed) or ``[min, max]`` (uniform draw),
    both ends inside ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``). Stored as a :class:`Range`."""
    left = "(" if lo_open else "["

    def check(r: Range) -> Range:
        if r.min < lo or (lo_open and r.min <= lo) or r.max > hi:
            raise ValueError(f"must lie in {left}{lo:g}, {hi:g}], got [{r.min:g}, {r.max:g}]")
        return r
    return Annotated[Range, BeforeValidator(_number_to_range), AfterValidator(check)]
