"""pydantic's validation errors in the file's own terms: one key and what was expected.

`parse_scenario` reports one error of a bad file (`first_error`), as `describe` words it: the
key as the file writes it (`controller.gain`, not pydantic's union tags), what was expected, what
was got (`short`: a bounded repr) and, for an unknown key or kind, "did you mean" the closest one.
"""

from __future__ import annotations

import re
import reprlib
import typing
from functools import lru_cache
from typing import Any

from pydantic import BaseModel

from twir_mj.controllers.registry import CONTROLLER_KINDS, GAIN_TAGS, KIND_OPTIONS
from twir_mj.errors import did_you_mean
from twir_mj.scenario.yaml_input import one_line

__all__ = ["describe", "first_error", "key_part", "short"]

_REPR = reprlib.Repr()
_REPR.maxstring, _REPR.maxother, _REPR.maxlong = 60, 60, 40
_REPR.maxlist = _REPR.maxtuple = _REPR.maxset = _REPR.maxfrozenset = _REPR.maxdeque = 6
_REPR.maxdict, _REPR.maxlevel = 4, 3


def short(value: Any, limit: int = 60) -> str:
    """repr(value), cut to `limit` characters: an error line stays one short line.

    Bounded whatever the value: reprlib looks at a few items of a container and the start of a
    string, so an alias bomb or a 10,000-character string costs nothing here."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        return f"an integer of {value.bit_length()} bits"  # repr of > 4300 digits raises
    try:
        text = _REPR.repr(value)
    except Exception:  # noqa: BLE001 - a repr that fails still gets a name
        text = f"<{type(value).__name__}>"
    return one_line(text, limit)


def key_part(part: Any) -> str:
    """One step of an error's location as the key shows it: a short printable key as it is."""
    if isinstance(part, int) and not isinstance(part, bool):
        return str(part) if abs(part) < 10**12 else short(part, 20)
    text = part if isinstance(part, str) else short(part, 40)
    return text if len(text) <= 40 and text.isprintable() else short(text, 40)


@lru_cache(maxsize=None)
def _model_keys(model: type[BaseModel]) -> frozenset[str]:
    """Every key any model reachable from `model` (a pydantic model class) accepts."""
    seen: set[int] = set()
    keys: set[str] = set()

    def walk(tp: Any) -> None:
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            if id(tp) in seen:
                return
            seen.add(id(tp))
            for name, f in tp.model_fields.items():
                keys.add(f.alias or name)
                walk(f.annotation)
        for arg in typing.get_args(tp):
            walk(arg)

    walk(model)
    return frozenset(keys)


def _unknown_key_hint(err: dict[str, Any], errors: list[dict[str, Any]], model: type[BaseModel]) -> str:
    """A suggestion for an unknown key: a required key missing beside it first, else any key of `model`."""
    loc = err["loc"]
    word = loc[-1] if loc and isinstance(loc[-1], str) else None
    if word is None:
        return ""
    siblings = [e["loc"][-1] for e in errors if e["type"] == "missing" and tuple(e["loc"][:-1]) == tuple(loc[:-1])]
    hint = did_you_mean(word, [k for k in siblings if isinstance(k, str)])
    if hint:
        return hint
    return did_you_mean(word, _model_keys(model))


def first_error(errors: list[dict[str, Any]]) -> dict[str, Any]:
    """The error to report: an unknown key before a missing one (a typo explains the missing key)."""
    for err in errors:
        if err["type"] == "extra_forbidden":
            return err
    return errors[0]


def _unknown_option(kind: str, option: str) -> tuple[str, str]:
    """(key, why) of an unknown key `option` in a `controller:` mapping of `kind`, in its own options."""
    own = KIND_OPTIONS[kind]
    if any(option in o for o in KIND_OPTIONS.values()):
        return f"controller.{option}", f"not an option of controller kind {kind!r} (its options: {', '.join(own) or 'none'})"
    hint = did_you_mean(option, own)
    return f"controller.{option}", f"unknown key{hint or f' (the options of {kind!r}: ' + (', '.join(own) or 'none') + ')'}"


def _union_tag(err: dict[str, Any], key: str) -> tuple[str, str]:
    """(key, why) of a missing or unknown `kind` of a discriminated union (a reference, a disturbance, …)."""
    ctx = err.get("ctx") or {}
    where = f"{key}.kind" if key else "kind"
    if "tag" not in ctx:
        return where, "expected a kind (required)"
    expected = str(ctx.get("expected_tags", "")).replace(chr(39), "")
    tags = [t.strip() for t in expected.split(",")]
    hint = did_you_mean(ctx["tag"], tags) if isinstance(ctx["tag"], str) else ""
    if hint:  # the suggestion first: a long list of kinds is cut at the line's end
        return where, f"got {short(ctx['tag'])}{hint}; expected one of {expected}"
    return where, f"expected one of {expected} (got {short(ctx['tag'])})"


def describe(err: dict[str, Any], errors: list[dict[str, Any]], model: type[BaseModel]) -> tuple[str, str]:
    """(key, what was expected) of pydantic's error `err` (one of `errors`, validating `model`)."""
    loc = [
        p
        for p in err["loc"]
        if not (isinstance(p, str) and (p.startswith(("function-", "tagged-union")) or p in GAIN_TAGS))
    ]
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "missing" and loc and isinstance(loc[-1], int):  # a list too short for a tuple
        msg = f"too few values: expected an item at index {loc.pop()}"
    if len(loc) >= 2 and loc[0] == "controller" and isinstance(loc[1], str) and loc[1] in CONTROLLER_KINDS:
        kind = str(loc.pop(1))  # the union's tag: the file says it as controller.kind
        if err["type"] == "extra_forbidden" and len(loc) == 2 and isinstance(loc[1], str):
            return _unknown_option(kind, loc[1])
    key = ".".join(key_part(p) for p in loc)
    if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
        return _union_tag(err, key)
    field_msg = re.match(r"(\w+): (.*)", msg)
    if err["type"] == "value_error" and field_msg:  # a model validator naming the field it rejects
        return f"{key}.{field_msg[1]}" if key else field_msg[1], field_msg[2]
    if err["type"] == "extra_forbidden":
        msg = "unknown key" + _unknown_key_hint(err, errors, model)
    elif err["type"] == "string_type" and isinstance(err.get("input"), bool) and msg.startswith("Keys"):
        msg = f"{msg} (got {err['input']}: YAML reads an unquoted yes/no/on/off/true/false as a boolean)"
    elif "input" in err and err["type"] != "missing":
        msg = f"{msg} (got {short(err['input'])})"
    return key or "(top level)", msg
