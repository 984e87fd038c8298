"""Pydantic validation errors → one-line :class:`InstanceError` naming the field."""

from __future__ import annotations

from typing import TYPE_CHECKING, TypeVar

from pydantic import BaseModel, ValidationError

from airsurv_opt.errors import InstanceError

if TYPE_CHECKING:
    from pathlib import Path

_ModelT = TypeVar("_ModelT", bound=BaseModel)


def build_validated(model: type[_ModelT], source: str, fields: dict) -> _ModelT:
    """``model(**fields)``; a validation error becomes ``InstanceError("<source>: field 'x': ...")``.

    Whole-model checks (no field location) start their message with ``"<field>: "``.
    """
    try:
        return model(**fields)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        if not loc:
            loc, _, msg = msg.partition(": ")
        raise InstanceError(f"{source}: field '{loc}': {msg}") from None


def read_json_file(path: str | Path) -> object:
    """Parsed JSON of ``path``; a missing file or invalid JSON is a one-line InstanceError."""
    import json
    from pathlib import Path

    p = Path(path)
    try:
        return json.loads(p.read_text())
    except FileNotFoundError:
        raise InstanceError(f"{p}: no such file") from None
    except json.JSONDecodeError as exc:
        raise InstanceError(f"{p}: line {exc.lineno}: invalid JSON: {exc.msg}") from None
