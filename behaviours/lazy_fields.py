"""Dataclass fields whose default is built the first time it is read (the configuration's
node sections: their defaults live beside the code they configure, which imports scipy,
scikit-learn and OpenCV; built when read, a configuration loads without importing them)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, Generic, TypeVar, cast, overload

__all__ = ["BuiltWhenRead", "section_summary"]

_T = TypeVar("_T")


class _Unset:
    """The value of a :class:`BuiltWhenRead` field not given to the constructor."""

    def __repr__(self) -> str:
        return "<default>"


_UNSET = _Unset()


class BuiltWhenRead(Generic[_T]):
    """A frozen dataclass field whose default is built the first time it is read.

    The push pipeline's defaults live beside the code they configure, which imports scipy,
    scikit-learn and OpenCV; built when read, a configuration is loaded (``interseg tree``,
    ``--help``) without importing them.
    """

    def __init__(self, make: Callable[[], _T]) -> None:
        self._make = make
        self._name = ""

    def __set_name__(self, owner: type[Any], name: str) -> None:
        self._name = "_" + name

    @overload
    def __get__(self, obj: None, owner: type[Any]) -> _Unset: ...
    @overload
    def __get__(self, obj: object, owner: type[Any]) -> _T: ...
    def __get__(self, obj: object | None, owner: type[Any]) -> _T | _Unset:
        if obj is None:  # the dataclass asks for the field's default
            return _UNSET
        value = obj.__dict__.get(self._name, _UNSET)
        if isinstance(value, _Unset):
            value = self._make()
            obj.__dict__[self._name] = value
        return cast(_T, value)

    def __set__(self, obj: object, value: _T | _Unset) -> None:
        obj.__dict__[self._name] = value

    def built(self, obj: object) -> bool:
        """Whether ``obj``'s value was given or has been built."""
        return not isinstance(obj.__dict__.get(self._name, _UNSET), _Unset)


def section_summary(section: Any) -> dict[str, Any]:
    """A section's fields as JSON-friendly values; a :class:`BuiltWhenRead` field not given
    nor read yet is ``"defaults"`` (reading it would import the code it configures)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(section):
        lazy = type(section).__dict__.get(f.name)
        if isinstance(lazy, BuiltWhenRead) and not lazy.built(section):
            out[f.name] = "defaults"
            continue
        value = getattr(section, f.name)
        is_instance = dataclasses.is_dataclass(value) and not isinstance(value, type)
        out[f.name] = dataclasses.asdict(value) if is_instance else value
    return out
