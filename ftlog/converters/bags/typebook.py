"""Message definitions of one file, kept per message type: the file's own are the truth, and never clash.

A recording embeds the definition of each message type it holds (ROS 1 connection headers, MCAP
schemas, ROS 2 metadata). Two of them may define one dependency differently (a republished type
of another ROS release), or differ from the type store rosbags ships (an older
`rosbag2_interfaces/msg/WriteSplitEvent`). Each message type here gets a type store of its own,
made from its own definition; what the definition leaves out comes from the release's built-in
store. A definition that cannot be parsed or registered makes only its own type unreadable, with
a one-line reason.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

MAX_REASON = 160  # characters of a parser's message kept in a note


def one_line(exc: BaseException) -> str:
    """Return an exception as one short line: its type and the first line of its message."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if len(text) > MAX_REASON:
        text = text[: MAX_REASON - 1] + "…"
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


@cache
def builtin(store: Stores) -> dict[str, Any]:
    """Return the field definitions of one of rosbags' built-in stores (read once per process)."""
    return dict(get_typestore(store).fielddefs)


def _names(detail: Any) -> list[str]:  # noqa: ANN401 - rosbags' nested field tuples
    """Return the message type names a field's (node, detail) refers to."""
    node, inner = detail
    if node == Nodetype.NAME:
        return [inner]
    if node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return _names(inner[0])
    return []


def missing_from(fielddefs: dict[str, Any], msgtype: str, source: dict[str, Any]) -> dict[str, Any]:
    """Return the definitions in `source` of the types `msgtype` needs that `fielddefs` lacks.

    With an empty `source`, any name missing (and not found) is returned with the value None.
    """
    found: dict[str, Any] = {}
    todo = [msgtype]
    while todo:
        name = todo.pop()
        spec = fielddefs.get(name) or found.get(name)
        if spec is None:
            if name not in source:
                if not source:
                    found[name] = None  # only asked whether something is missing
                continue  # left for the store to report
            spec = found[name] = source[name]
        for _, detail in spec[1]:
            todo += [n for n in _names(detail) if n not in fielddefs and n not in found]
    return found


class TypeBook:
    """The type stores of one file, one per message type, built on first use."""

    def __init__(self, fallback: Stores = Stores.LATEST) -> None:
        self.fallback = fallback
        self._texts: dict[str, tuple[str, str]] = {}  # msgtype -> (definition, 'msg' or 'idl')
        self._stores: dict[str, Any] = {}
        self.unreadable: dict[str, str] = {}  # msgtype -> why it cannot be decoded

    def add(self, msgtype: str, definition: str, kind: str = "msg") -> None:
        """Record the definition a file gives for `msgtype` (an empty one: the built-in store's)."""
        if msgtype in self._texts and self._texts[msgtype][0] != definition:
            if not self._texts[msgtype][0]:
                self._texts[msgtype] = (definition, kind)
            return  # the first definition of a type in a file is the one its messages are read with
        self._texts.setdefault(msgtype, (definition, kind))

    def __contains__(self, msgtype: str) -> bool:
        return msgtype in self._texts and msgtype not in self.unreadable

    def store(self, msgtype: str) -> Any:  # noqa: ANN401 - a rosbags Typestore
        """Return the type store `msgtype` is decoded with (KeyError when it cannot be)."""
        if msgtype in self._stores:
            return self._stores[msgtype]
        if msgtype in self.unreadable:
            raise KeyError(msgtype)
        definition, kind = self._texts.get(msgtype, ("", "msg"))
        store = get_typestore(Stores.EMPTY)
        try:
            if definition:
                store.register(
                    get_types_from_idl(definition)
                    if kind == "idl"
                    else get_types_from_msg(definition, msgtype)
                )
            have = dict(store.fielddefs)
            if missing_from(have, msgtype, {}) or msgtype not in have:  # the built-in store only when needed
                store.register(missing_from(have, msgtype, builtin(self.fallback)))
        except Exception as exc:  # noqa: BLE001 - whatever the parser raises, only this type is lost
            self.unreadable[msgtype] = one_line(exc)
            raise KeyError(msgtype) from None
        if msgtype not in store.fielddefs:
            self.unreadable[msgtype] = (
                f"no definition of it in the file or in rosbags' {self.fallback.name} store"
            )
            raise KeyError(msgtype)
        self._stores[msgtype] = store
        return store

    def fielddefs(self, msgtype: str) -> dict[str, Any]:
        """Return the field definitions `msgtype` and its dependencies are decoded with."""
        return dict(self.store(msgtype).fielddefs)

    def check_all(self) -> None:
        """Build every type's store now, so that `unreadable` lists every type that cannot be read."""
        for msgtype in list(self._texts):
            try:
                self.store(msgtype)
            except KeyError:
                continue


__all__ = ["TypeBook", "one_line"]
