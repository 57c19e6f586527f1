"""Declared scene parameters: default, unit, meaning, and parsing from strings.

A case module declares ``PARAMETERS = {"name": Parameter(default, unit, doc)}``
and calls ``resolve(PARAMETERS, given, case_name)``: unknown names are
rejected with a did-you-mean and the list of parameters; values given as
strings (from ``--set name=value``) are parsed to the default's type.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from flexdae.errors import InputError


@dataclass(frozen=True)
class Parameter:
    default: object
    unit: str
    doc: str

    def parse(self, name: str, value, case: str):
        kind = type(self.default)
        if isinstance(value, str) and kind is not str:
            text = value.strip()
            try:
                if kind is bool:
                    low = text.lower()
                    if low not in ("true", "false", "1", "0", "yes", "no"):
                        raise ValueError
                    return low in ("true", "1", "yes")
                if kind is int:
                    return int(text)
                value = float(text)
            except ValueError:
                raise InputError(
                    f"{case}: parameter {name}={value!r} does not parse as {kind.__name__} "
                    f"[{self.unit}]\n{describe_table(case)}"
                ) from None
        if kind is float:
            if isinstance(value, bool | np.bool_) or not isinstance(
                value, int | float | np.integer | np.floating
            ):
                raise InputError(f"{case}: parameter {name} must be a number, got {value!r}")
            try:
                value = float(value)
            except OverflowError:  # an int beyond the float range
                value = math.inf
            if not math.isfinite(value):
                raise InputError(f"{case}: parameter {name} must be finite, got {value!r}")
        elif kind is int:
            if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
                raise InputError(f"{case}: parameter {name} must be an integer, got {value!r}")
            value = int(value)
        elif kind is str and not isinstance(value, str):
            raise InputError(f"{case}: parameter {name} must be a string, got {value!r}")
        elif kind is bool:
            if not isinstance(value, bool | np.bool_):
                raise InputError(f"{case}: parameter {name} must be true/false, got {value!r}")
            value = bool(value)
        return value


_TABLES: dict = {}


def describe(params: dict) -> str:
    width = max(len(k) for k in params)
    return "\n".join(
        f"  {k:<{width}}  default {p.default!r:<12} [{p.unit}]  {p.doc}" for k, p in params.items()
    )


def describe_table(case: str) -> str:
    params = _TABLES.get(case)
    return f"parameters of {case}:\n{describe(params)}" if params else ""


def resolve(params: dict, given: dict, case: str) -> dict:
    """Defaults overridden by ``given``; unknown names and bad values raise InputError."""
    _TABLES[case] = params
    if not isinstance(given, Mapping):
        raise InputError(f"{case}: parameters must be a mapping name -> value, got {given!r}")
    out = {k: p.default for k, p in params.items()}
    for k, v in given.items():
        if not isinstance(k, str):
            raise InputError(
                f"{case}: parameter names are strings, got {k!r}\n{describe_table(case)}"
            )
        if k not in params:
            close = difflib.get_close_matches(k, list(params), n=1)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            raise InputError(f"{case}: unknown parameter {k!r}.{hint}\n{describe_table(case)}")
        out[k] = params[k].parse(k, v, case)
    return out


# the case parameters that are options of ``flexdae.simulate`` of the same name
SOLVER_PARAMETERS = (
    "formulation",
    "rtol",
    "max_order",
    "elastic_atol",
    "dt_out",
    "initial",
    "divergence_bound",
)


def solver_options(p: dict, more: Mapping | None = None) -> dict:
    """The ``simulate`` options among a case's resolved parameters ``p`` (those of
    ``SOLVER_PARAMETERS`` the case declares), so a case's ``run`` is
    ``simulate(build(**p), p["t_end"], **solver_options(p))``; ``more`` (options
    such as ``save`` or a resumed run's ``initial``) overrides them."""
    return {**{k: p[k] for k in SOLVER_PARAMETERS if k in p}, **dict(more or {})}
