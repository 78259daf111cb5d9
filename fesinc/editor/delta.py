"""Deltas between two editing states: an update carries what changed, not the whole state.

The page holds the last state the server sent it. An answer to an operation then
carries a *delta* from the version the page holds (``X-Fesinc-Since``) to the new
one, instead of the whole state (677 KB at 1000 control points for a move that
changes a handful of points). A delta is a JSON object::

    {"base": 11, "version": 12, "changes": CHANGES}

and ``CHANGES`` is, recursively, one of:

- an object's changes ``{"kind": "object", "set": {field: value}, "sub": {field:
  CHANGES}, "unset": [field]}``: fields replaced whole, fields changed inside, fields
  gone (each part left out when empty);
- a keyed list's changes ``{"kind": "list", "key": "id", "changed": [entry],
  "removed": [key], "order": [key]}``: entries new or changed (whole), keys gone, and
  the keys in their new order when they are not the old order less the removed ones
  with the new ones appended;
- a table's changes (an object keyed by names, such as the domains' bounds)
  ``{"kind": "map", "changed": {name: value}, "removed": [name]}``.

Which parts of a state are keyed lists or tables is :data:`STATE_PARTS`; any other
field is compared as a whole and sent whole when it changed. :func:`apply` (and its
twin ``applyDelta`` in the page's ``static/delta.js``) turns the base state and the
delta into exactly the new state. :class:`Sent` keeps the last few states sent,
by version, so that each client gets its delta from the version it holds, and a
full state when that version is no longer kept.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["STATE_PARTS", "Keyed", "Sent", "Table", "apply", "changes", "delta"]


@dataclass(frozen=True)
class Keyed:
    """A list of objects, each named by its field ``key`` (unique in the list)."""

    key: str


@dataclass(frozen=True)
class Table:
    """An object keyed by names (any names), each value compared and sent whole."""


Part = Keyed | Table | Mapping[str, "Part"]
"""How a part of a state is compared: a keyed list, a table, or an object of parts."""

STATE_PARTS: Mapping[str, Part] = {
    "cps": Keyed("id"),
    "constraints": Keyed("id"),
    "parameters": Keyed("name"),
    "instances": Keyed("name"),
    "backends": Keyed("name"),
    "domains": {"bounds": Table()},
}
"""The parts of the editing state diffed inside; every other field is diffed whole."""


def _same(a: Any, b: Any) -> bool:
    return a is b or (type(a) is type(b) and a == b)


def changes(old: Any, new: Any, part: Part) -> dict[str, Any] | None:
    """What changed from ``old`` to ``new`` under ``part``, or ``None`` when nothing did.

    Parameters
    ----------
    old, new
        Two JSON values of the same part (objects, lists of objects, tables).
    part
        How they are compared (:class:`Keyed`, :class:`Table`, or a mapping of the
        parts of an object's fields).

    Returns
    -------
    dict or None
        The changes (see the module's description), or ``None`` when ``new`` equals
        ``old``.

    Raises
    ------
    TypeError
        ``old`` and ``new`` are not of the kind ``part`` describes (a keyed list with
        a repeated or missing key, say): the caller sends the value whole instead.
    """
    if isinstance(part, Keyed):
        return _list_changes(old, new, part.key)
    if isinstance(part, Table):
        return _table_changes(old, new)
    return _object_changes(old, new, part)


def _object_changes(old: Any, new: Any, parts: Mapping[str, Part]) -> dict[str, Any] | None:
    if not isinstance(old, dict) or not isinstance(new, dict):
        raise TypeError("an object's changes need two objects")
    set_: dict[str, Any] = {}
    sub: dict[str, Any] = {}
    for name, value in new.items():
        if name not in old:
            set_[name] = value
            continue
        before = old[name]
        if before is value:
            continue
        part = parts.get(name)
        if part is not None:
            try:
                inner = changes(before, value, part)
            except TypeError:
                set_[name] = value
            else:
                if inner is not None:
                    sub[name] = inner
        elif not _same(before, value):
            set_[name] = value
    return _parts("object", set=set_, sub=sub, unset=[name for name in old if name not in new])


def _parts(kind: str, **parts: Any) -> dict[str, Any] | None:
    """The changes of ``kind`` with their non-empty ``parts``, or ``None`` when all are empty."""
    kept = {name: part for name, part in parts.items() if part}
    return {"kind": kind, **kept} if kept else None


def _keys(entries: Any, key: str) -> list[Any]:
    if not isinstance(entries, list) or not all(isinstance(e, dict) and key in e
                                                for e in entries):
        raise TypeError(f"a keyed list needs objects with {key!r}")
    keys = [e[key] for e in entries]
    if len(set(keys)) != len(keys):
        raise TypeError(f"a keyed list needs unique {key!r}")
    return keys


def _list_changes(old: Any, new: Any, key: str) -> dict[str, Any] | None:
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        # the usual case (a move, a freeze): the same keys in the same order, a few entries
        # changed; the entries that are the very same objects are not looked into
        moved = [(o, e) for o, e in zip(old, new, strict=True) if o is not e]
        if all(isinstance(e, dict) and isinstance(o, dict) and key in e and key in o
               and o[key] == e[key] for o, e in moved):
            changed = [e for o, e in moved if not _same(o, e)]
            return {"kind": "list", "key": key, "changed": changed} if changed else None
    old_keys, new_keys = _keys(old, key), _keys(new, key)
    before = dict(zip(old_keys, old, strict=True))
    now = set(new_keys)
    changed = [e for k, e in zip(new_keys, new, strict=True)
               if k not in before or not _same(before[k], e)]
    removed = [k for k in old_keys if k not in now]
    kept = [k for k in old_keys if k in now]
    expected = kept + [e[key] for e in changed if e[key] not in before]
    out = _parts("list", changed=changed, removed=removed,
                 order=new_keys if expected != new_keys else None)
    return None if out is None else {"kind": "list", "key": key, **out}


def _table_changes(old: Any, new: Any) -> dict[str, Any] | None:
    if not isinstance(old, dict) or not isinstance(new, dict):
        raise TypeError("a table's changes need two objects")
    return _parts("map", changed={k: v for k, v in new.items()
                                  if k not in old or not _same(old[k], v)},
                  removed=[k for k in old if k not in new])


def delta(old: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    """The delta from the state ``old`` to the state ``new`` (both with a ``version``).

    Parameters
    ----------
    old, new
        Two editing states (:meth:`fesinc.editor.server.Editor.state`).

    Returns
    -------
    dict
        ``{"base": old version, "version": new version, "changes": ...}``; ``changes``
        is ``None`` when the states are equal.
    """
    return {"base": old["version"], "version": new["version"],
            "changes": _object_changes(dict(old), dict(new), STATE_PARTS)}


def apply(state: Mapping[str, Any], d: Mapping[str, Any]) -> dict[str, Any]:
    """The state ``d`` leads to from ``state`` (which is left as it is).

    Parameters
    ----------
    state
        The state the delta was made from (its ``version`` is ``d["base"]``).
    d
        A delta made by :func:`delta`.

    Returns
    -------
    dict
        The new state; unchanged parts are shared with ``state``.

    Raises
    ------
    ValueError
        ``state`` is not the delta's base version.
    """
    if state.get("version") != d["base"]:
        raise ValueError(f"a delta from version {d['base']} applied to version "
                         f"{state.get('version')}")
    out = dict(state) if d["changes"] is None else _apply(state, d["changes"])
    out["version"] = d["version"]
    return dict(out)


def _apply(value: Any, ch: Mapping[str, Any]) -> Any:
    kind = ch["kind"]
    if kind == "object":
        out = {k: v for k, v in value.items() if k not in ch.get("unset", ())}
        for k, inner in ch.get("sub", {}).items():
            out[k] = _apply(out[k], inner)
        out.update(ch.get("set", {}))
        return out
    if kind == "map":
        gone = set(ch.get("removed", ()))
        table = {k: v for k, v in value.items() if k not in gone}
        table.update(ch.get("changed", {}))
        return table
    key = ch["key"]
    gone = set(ch.get("removed", ()))
    fresh = {e[key]: e for e in ch.get("changed", ())}
    entries = [fresh.pop(e[key], e) for e in value if e[key] not in gone]
    entries += fresh.values()
    if "order" in ch:
        at = {e[key]: e for e in entries}
        entries = [at[k] for k in ch["order"]]
    return entries


class Sent:
    """The last ``keep`` states sent, by version: each client's delta is made from the
    version it holds.

    Parameters
    ----------
    keep
        How many versions to keep (a client further behind gets a full state).
    """

    def __init__(self, keep: int = 8) -> None:
        self.keep = keep
        self._states: OrderedDict[int, dict[str, Any]] = OrderedDict()

    def latest(self) -> dict[str, Any] | None:
        """The last state recorded, or ``None``.

        Returns
        -------
        dict or None
            The state.
        """
        return next(reversed(self._states.values()), None)

    def record(self, state: dict[str, Any]) -> None:
        """Keep ``state`` as the one of its version (the oldest kept is dropped).

        Parameters
        ----------
        state
            A state with its ``version``.
        """
        self._states[state["version"]] = state
        self._states.move_to_end(state["version"])
        while len(self._states) > self.keep:
            self._states.popitem(last=False)

    def answer(self, state: dict[str, Any], since: int | None) -> dict[str, Any]:
        """What to send a client holding version ``since`` for ``state``: ``{"delta": ...}``
        when that version is kept, else ``{"state": state}``.

        Parameters
        ----------
        state
            The current state (recorded already).
        since
            The version the client holds (``None``: it asks for the whole state).

        Returns
        -------
        dict
            ``{"delta": d}`` or ``{"state": state}``.
        """
        base = None if since is None else self._states.get(since)
        if base is None:
            return {"state": state}
        return {"delta": delta(base, state)}
