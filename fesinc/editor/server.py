"""The editor's web server: a JSON API over one editing :class:`~fesinc.session.Session`.

The page (``static/``) keeps no state of its own that matters: every answer of
the API carries the editing state (the animation, its domains, the constraints as
sentences, undo/redo availability...), as a delta from the page's version, and the
page redraws from it after every call, so a refused or failed operation can never
leave the page and the session disagreeing.

Security (the server drives files on the user's disk, so a web page elsewhere
must not be able to reach it):

- it is meant to be bound to ``127.0.0.1`` only (:mod:`fesinc.editor.cli` does);
- every request whose ``Host`` is not ``127.0.0.1:PORT`` or ``localhost:PORT``
  is refused (DNS rebinding), and so is every request with an ``Origin`` other
  than the server's own (cross-site requests);
- every API call needs the random per-run token, in the ``X-Fesinc-Token``
  header or the ``token`` query parameter;
- no file path comes from the page except "save as", whose rule is in
  :meth:`Editor.save_as_target`.

Limits (a client that sends garbage gets a fast answer, and the next client is served):
a request body is at most :data:`MAX_BODY` bytes (413 beyond), must be
``application/json`` (415 otherwise; a form or ``text/plain`` post is a cross-site
shape) and a JSON object nested at most :data:`MAX_DEPTH` deep with at most
:data:`MAX_NODES` values (400). Every number goes through the bounded parser of
:mod:`fesinc.model.numbers` and every text must be UTF-8 writable, all before the
session lock is taken: the lock is held only for the operation itself.

Unsaved changes are written after every change to a recovery file beside the
original (:func:`recovery_path`), in the background a moment after the last change
(:mod:`fesinc.editor.recovery`), removed on save, and offered back when the same file
is opened again.

Every answer carries the state after the operation, as a delta from the version the
page holds (:mod:`fesinc.editor.delta`; the page says which in ``X-Fesinc-Since``), or
whole on the first load and for a version the server no longer keeps.
"""

from __future__ import annotations

import contextlib
import hmac
import secrets
import socket
import threading
import time
import warnings
from collections.abc import Awaitable, Callable, Mapping
from datetime import UTC, datetime
from fractions import Fraction
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Receive, Scope, Send

from fesinc import blocks
from fesinc.api import domains as fesinc_domains
from fesinc.editor.delta import Sent, delta
from fesinc.editor.recovery import RecoveryWriter
from fesinc.editor.snapshot import StateBuilder, float_of, strategy_lists, text_of
from fesinc.errors import FesincError, FormatError, InconsistentError, ModelError
from fesinc.io.jsonformat import (
    audio_file,
    constraint_from_json,
    dumps,
    load,
    parse_json_text,
    requirement_to_json,
)
from fesinc.model.animation import Model, Strategy
from fesinc.model.constraints import split_variable
from fesinc.model.numbers import NumberText, fraction_text, to_fraction
from fesinc.session import MoveResult, Session
from fesinc.strategies import resolve

STATIC = Path(__file__).resolve().parent / "static"
TOKEN_HEADER = "x-fesinc-token"
SINCE_HEADER = "x-fesinc-since"  # the version of the state the page holds (answers: deltas)
RECOVERY_SUFFIX = ".fesinc-recovery.json"
SMALL_BODY = 2048  # bytes: a request body this small is parsed on the event loop
READ_ONLY = frozenset({"preview", "group_domain", "why", "group_why", "controls",
                       "constraint_forms", "preview_controls"})  # no new state

Handler = Callable[[dict[str, Any]], dict[str, Any] | None]

MAX_BODY = 1 << 20
"""Largest request body in bytes (the page's biggest call, a constraint, is under 1 KB)."""
MAX_DEPTH = 16
"""Deepest JSON nesting a request body may have (a constraint object is 3 deep)."""
MAX_NODES = 10_000
"""Most JSON values (objects, arrays, strings, numbers...) a request body may hold."""


class RequestError(FesincError):
    """A request refused before it reaches the session: ``status`` is its HTTP status."""

    def __init__(self, status: int, message: str) -> None:
        self.status = status
        super().__init__(message)


def parse_body(raw: bytes) -> dict[str, Any]:
    """A request body as a JSON object, every number an exact ``int``/``Fraction``.

    Bounded: nesting beyond :data:`MAX_DEPTH`, more than :data:`MAX_NODES` values,
    numbers outside the rules of :func:`~fesinc.model.numbers.to_fraction` and text
    UTF-8 cannot write are refused with :class:`RequestError` (400), naming the field.
    """
    if not raw.strip():
        return {}
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RequestError(400, f"the request body is not UTF-8 (byte {exc.start})") from None
    try:
        doc = parse_json_text(text, "the request body")
    except FesincError as exc:
        raise RequestError(400, " ".join(str(exc).split())) from None
    if not isinstance(doc, dict):
        raise RequestError(400, "the request body must be a JSON object")
    try:
        return _exact(doc)
    except ModelError as exc:
        raise RequestError(400, str(exc)) from None


def _exact(doc: dict[str, Any]) -> dict[str, Any]:
    """Check depth and size, and turn every :class:`NumberText` into an ``int`` (an integer
    literal) or a ``Fraction``, in place, iteratively (no recursion a body can exhaust)."""
    count = 0
    stack: list[tuple[Any, str, int]] = [(doc, "", 1)]
    while stack:
        node, path, depth = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise RequestError(400, f"the request body has more than {MAX_NODES} values")
        if depth > MAX_DEPTH:
            raise RequestError(400, f"the request body is nested more than {MAX_DEPTH} deep "
                               f"(at {path or 'the top'})")
        items = node.items() if isinstance(node, dict) else enumerate(node) \
            if isinstance(node, list) else ()
        for key, value in items:
            where = f"{path}[{key}]" if isinstance(key, int) else \
                f"{path}.{key}" if path else str(key)
            if isinstance(value, dict | list):
                stack.append((value, where, depth + 1))
                continue
            count += 1
            if count > MAX_NODES:
                raise RequestError(400, f"the request body has more than {MAX_NODES} values")
            if isinstance(value, NumberText):
                node[key] = _number(value, where)
    return doc


def _number(value: NumberText, where: str) -> int | Fraction:
    x = to_fraction(value, where)
    literal = value.text.lstrip("-")
    return int(x) if literal.isdigit() else x


def recovery_path(path: str | Path) -> Path:
    """Where the unsaved changes of ``path`` are kept: ``.NAME.fesinc-recovery.json`` beside it."""
    p = Path(path)
    return p.with_name(f".{p.name}{RECOVERY_SUFFIX}")


def new_token() -> str:
    """A random per-run token (URL-safe, 128 bits)."""
    return secrets.token_urlsafe(16)


# --- the state the page draws ------------------------------------------------------------------

def cps_of_origin(origin: str, model: Model) -> tuple[str, ...]:
    """The control points a row origin (constraint id or implicit name) is about."""
    con = model.constraint.get(origin)
    if con is not None:
        return con.cps()
    req = model.requirement.get(origin)
    if req is not None:  # the points of its generated rows
        return tuple(dict.fromkeys(name.rpartition(".")[0] for spec in req.row_specs(model)
                                   for name, _ in spec.terms))
    kind, colon, rest = origin.partition(":")
    if not colon:
        return ()
    if kind == "order":
        return tuple(x for x in rest.split("<") if x in model.cp)
    ref = rest
    if "." in rest:
        with contextlib.suppress(FesincError):
            ref = split_variable(rest)[0]
    return (ref,) if ref in model.cp else ()


def _move_json(r: MoveResult) -> dict[str, Any]:
    return {"requested": {k: float(x) for k, x in r.requested.items()},
            "applied": {k: float(x) for k, x in r.applied.items()},
            "changed": list(r.changed)}


def face_config(doc: Mapping[str, Any] | None) -> dict[str, Any]:
    """The preview face's mapping, checked: ``{"rules": [{"prefix", "character"}], "map":
    {parameter: feature}}`` (both optional).

    Parameters
    ----------
    doc
        The mapping as read from JSON, or ``None`` (no rules: prefixes are guessed).

    Returns
    -------
    dict
        ``{"rules": [...], "map": {...}}`` with strings only.

    Raises
    ------
    FesincError
        A field of the wrong kind or an unknown one, named.
    """
    if doc is None:
        return {"rules": [], "map": {}}
    if not isinstance(doc, Mapping) or set(doc) - {"rules", "map"}:
        raise FesincError("the face mapping must be an object with 'rules' and/or 'map'")
    rules = doc.get("rules", [])
    if not isinstance(rules, list) or not all(
            isinstance(r, Mapping) and set(r) == {"prefix", "character"}
            and all(isinstance(x, str) and x for x in r.values()) for r in rules):
        raise FesincError("face mapping: 'rules' must be a list of {\"prefix\", \"character\"}")
    table = doc.get("map", {})
    if not isinstance(table, Mapping) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in table.items()):
        raise FesincError("face mapping: 'map' must map parameter names to feature names")
    return {"rules": [dict(r) for r in rules], "map": dict(table)}


def file_audio(model: Model, path: str | Path) -> Path | None:
    """The sound file the ``audio`` field of the model read from ``path`` names, checked.

    Parameters
    ----------
    model
        The model.
    path
        Its file (a relative ``audio`` is relative to it).

    Returns
    -------
    Path or None
        The sound file, or ``None`` when the model names none.

    Raises
    ------
    FormatError
        The file is missing or cannot be read: one line naming the model's file, the
        ``$.audio`` field and the sound file.
    """
    found = audio_file(model, path)
    if found is None:
        return None
    if not found.is_file():
        why = "is a folder" if found.is_dir() else "no such file"
        raise FormatError(f"sound file {found}: {why}", file=str(path), path="$.audio")
    try:
        with found.open("rb"):
            pass
    except OSError as exc:
        raise FormatError(f"sound file {found}: cannot read: {exc.strerror or exc}",
                          file=str(path), path="$.audio") from None
    return found


class Editor:
    """The server side of one editing run: the session, its file rules and the recovery file.

    Thread-safe: every operation runs under one lock, so the page's calls are
    applied one at a time, in order.
    """

    def __init__(self, session: Session, *, face: Mapping[str, Any] | None = None,
                 audio: str | Path | None = None,
                 face_model: str | Path | None = None) -> None:
        self.session = session
        self.face: dict[str, Any] = face_config(face)
        self.audio = Path(audio) if audio is not None else None
        if self.audio is not None and not self.audio.is_file():
            raise FesincError(f"--audio {self.audio}: no such file")
        self.face_model = Path(face_model) if face_model is not None else None
        if self.face_model is not None:
            if not self.face_model.is_file():
                raise FesincError(f"--face-model {self.face_model}: no such file")
            if self.face_model.suffix.lower() != ".glb":
                raise FesincError(f"--face-model {self.face_model}: give a binary glTF "
                                  "(.glb), which carries its buffers inside")
        self.lock = threading.Lock()
        self.version = 0
        origin = session.path
        # "save as" stays in the folder of the file the editor was started on
        self.root = origin.resolve().parent if origin is not None else Path.cwd().resolve()
        self.restored = False  # a recovered animation not saved yet (unsaved even at undo start)
        self.offer: Model | None = None
        self.offer_time: str | None = None
        self.offer_error: str | None = None
        self.offer_older = False
        self._why_cache: tuple[Model, Any] | None = None  # certified domains of one model
        self._outer: Any = None  # the previews' outer bounder, fetched once (_outer_bounder)
        self.recovery = RecoveryWriter()
        self._builder = StateBuilder()
        self._sent = Sent()  # the last states sent, by version (deltas are made from them)
        if origin is not None:
            self._find_recovery(origin)

    @classmethod
    def open(cls, path: str | Path, backend: str | None = None, *,
             face: str | Path | Mapping[str, Any] | None = None,
             audio: str | Path | None = None,
             face_model: str | Path | None = None) -> Editor:
        """An editor on the model file ``path`` (a :class:`~fesinc.session.Session` on it).

        Parameters
        ----------
        path
            The model file.
        backend
            The backend name (``None``: the configured one).
        face
            The preview face's mapping: a JSON file or its content (:func:`face_config`).
        audio
            A sound file (WAV) played and scrubbed with the playhead (``None``: the one
            the file's ``audio`` field names, if any).
        face_model
            A GLB face whose morph targets are named like the parameters (3D preview).

        Returns
        -------
        Editor
            The editor, with the file's session.

        Raises
        ------
        FesincError
            The sound file the file's ``audio`` field names is missing or unreadable.
        """
        table: Mapping[str, Any] | None
        if isinstance(face, str | Path):
            try:
                table = parse_json_text(Path(face).read_text(encoding="utf-8"), str(face))
            except OSError as exc:
                raise FesincError(f"--face {face}: {exc.strerror or exc}") from None
        else:
            table = face
        session = Session.load(path, backend=backend)
        if audio is None:  # --audio overrides the file's own
            audio = file_audio(session.model, path)
        return cls(session, face=table, audio=audio, face_model=face_model)

    # --- recovery -------------------------------------------------------------------------

    def _find_recovery(self, origin: Path) -> None:
        rec = recovery_path(origin)
        if not rec.is_file():
            return
        try:
            model = load(rec)
        except FesincError as exc:
            self.offer_error = f"a recovery file was found but cannot be read: {exc}"
            return
        if dumps(model) == dumps(self.session.model):
            rec.unlink(missing_ok=True)  # nothing was lost
            return
        self.offer = model
        kept = rec.stat().st_mtime
        self.offer_time = datetime.fromtimestamp(kept, UTC).isoformat(timespec="seconds")
        self.offer_older = origin.stat().st_mtime > kept  # the file changed since

    @property
    def dirty(self) -> bool:
        """Whether there are unsaved changes (the session's, or a recovery file restored)."""
        return bool(self.session.dirty or self.restored)

    def _sync_recovery(self) -> None:
        """Keep the recovery file equal to the unsaved animation (or absent when saved), in
        the background (:class:`~fesinc.editor.recovery.RecoveryWriter`)."""
        if self.session.path is None or self.offer is not None:
            return
        self.recovery.put(recovery_path(self.session.path),
                          self.session.model if self.dirty else None)

    def restore(self, body: dict[str, Any]) -> dict[str, Any] | None:
        """Take the recovered animation (``accept: true``) or throw it away."""
        if self.offer is None:
            raise FesincError("there is no recovered animation to restore")
        if body.get("accept"):
            # a recovered animation the constraints refuse stays on offer (it can be discarded)
            self.session = Session(self.offer, backend=self.session.backend,
                                   path=self.session.path)
            self.restored = True
        self.offer = None
        self._sync_recovery()
        return None

    # --- save as --------------------------------------------------------------------------

    def save_as_target(self, typed: str, *, outside_ok: bool) -> Path:
        """The file a "save as" to ``typed`` writes, by this rule:

        - a relative path is taken relative to the folder of the file the editor was
          started on, and must stay inside that folder (no ``..`` out of it);
        - an absolute path inside that folder is fine; an absolute path elsewhere
          is accepted only with ``outside_ok`` (the page asks the user first);
        - the name must end in ``.json``; folders must exist.
        """
        typed = typed.strip()
        if not typed:
            raise FesincError("save as: type a file name")
        raw = Path(typed).expanduser()
        target = (raw if raw.is_absolute() else self.root / raw).resolve()
        inside = target.is_relative_to(self.root)
        if not inside and not (raw.is_absolute() and outside_ok):
            if raw.is_absolute():
                raise FesincError(f"save as: {target} is outside {self.root}; confirm to "
                                  "save there")
            raise FesincError(f"save as: {typed!r} leads outside {self.root}; type an "
                              "absolute path to save elsewhere")
        if target.suffix.lower() != ".json":
            raise FesincError(f"save as: {target.name!r} must end in .json")
        if not target.parent.is_dir():
            raise FesincError(f"save as: folder {target.parent} does not exist")
        if target.is_dir():
            raise FesincError(f"save as: {target} is a folder")
        return target

    # --- operations -----------------------------------------------------------------------

    def _fraction(self, body: Mapping[str, Any], key: str) -> Fraction:
        if key not in body:
            raise FesincError(f"missing field '{key}'")
        return to_fraction(body[key], key)

    def _opt_fraction(self, body: Mapping[str, Any], key: str) -> Fraction | None:
        return None if body.get(key) is None else self._fraction(body, key)

    def _string(self, body: Mapping[str, Any], key: str) -> str:
        value = body.get(key)
        if not isinstance(value, str) or not value:
            raise FesincError(f"field '{key}' must be a non-empty string")
        return value

    def op_move(self, body: dict[str, Any]) -> dict[str, Any]:
        """``move {cp, t?, v?}``: :meth:`Session.move <fesinc.session.Session.move>`; answers what
        was requested, applied and changed.
        """
        r = self.session.move(self._string(body, "cp"), t=self._opt_fraction(body, "t"),
                              v=self._opt_fraction(body, "v"))
        return {"move": _move_json(r)}

    def op_preview(self, body: dict[str, Any]) -> dict[str, Any]:
        """``preview {cp, t?, v?}``: where ``move`` would put every point, without moving
        (read only): ``{"preview": {id: [t, v]}, "dragged": [t_text, v_text]}``.

        The page shows this live while a point is dragged. It is the re-solve
        :meth:`Session.move <fesinc.session.Session.move>` makes, with the same
        arguments (its targets: the time clamped into its domain, then the value into
        its domain given that time), so the dragged point's own coordinates and every
        other point's are what the release gives (the engine is deterministic).
        ``preview`` holds the dragged point and every point whose coordinates change.
        """
        s = self.session
        cp = self._string(body, "cp")
        if cp not in s.model.cp:
            raise FesincError(f"no control point '{cp}'")
        requested = {f"{cp}.{coord}": x for coord in ("t", "v")  # t first, as move() does
                     if (x := self._opt_fraction(body, coord)) is not None}
        if not requested:
            return {"preview": {}}
        solution = resolve(s.model, s.model.strategy, s.backend, targets=requested,
                           domains=s.domains, suspects=requested, bounder=self._outer_bounder())
        moved = {name.rpartition(".")[0] for name in solution.changed} | {cp}
        placed = solution.model.cp
        return {"preview": {c: [float(placed[c].t), float(placed[c].v)] for c in sorted(moved)},
                "dragged": [fraction_text(placed[cp].t), fraction_text(placed[cp].v)]}

    def _outer_bounder(self) -> Any:
        """The engine's outer bounder (its default, by name) as one instance for every
        preview: fetching it by name reads the configuration files each time (several ms
        per preview in a folder with a large ``pyproject.toml``). The same backend as
        the engine's own fetch, so a preview stays the move's re-solve."""
        if self._outer is None:
            from fesinc.backends import registry
            from fesinc.strategies.engine import BOUNDER

            try:
                self._outer = registry.get(BOUNDER)
            except (LookupError, ImportError):
                self._outer = BOUNDER  # the engine falls back as it always does
        return self._outer

    def op_add_cp(self, body: dict[str, Any]) -> dict[str, Any]:
        """``add_cp {parameter, t, v}``: add a control point; answers its id as ``selected``."""
        new = self.session.add_cp(self._string(body, "parameter"), self._fraction(body, "t"),
                                  self._fraction(body, "v"))
        return {"selected": new}

    def op_delete_cp(self, body: dict[str, Any]) -> None:
        """``delete_cp {cp, cascade?}``: delete a control point (and, with ``cascade``, the
        constraints naming it).
        """
        self.session.delete_cp(self._string(body, "cp"), cascade=bool(body.get("cascade")))

    def _constraint(self, body: dict[str, Any]) -> Any:
        obj = body.get("constraint")
        if not isinstance(obj, dict):
            raise FesincError("field 'constraint' must be a constraint object")
        return constraint_from_json(obj, self.session.model, source="the constraint")

    def op_add_constraint(self, body: dict[str, Any]) -> dict[str, Any]:
        """``add_constraint {constraint}``: add a constraint given in the file format; answers its
        id.
        """
        return {"added": self.session.add_constraint(self._constraint(body))}

    def op_modify_constraint(self, body: dict[str, Any]) -> None:
        """``modify_constraint {id, constraint}``: replace constraint ``id``."""
        cid = self._string(body, "id")
        obj = body.get("constraint")
        if isinstance(obj, dict):
            obj = {**obj, "id": cid}
            body = {**body, "constraint": obj}
        self.session.modify_constraint(cid, self._constraint(body))

    def op_delete_constraint(self, body: dict[str, Any]) -> None:
        """``delete_constraint {id}``: delete a constraint."""
        self.session.delete_constraint(self._string(body, "id"))

    def op_freeze(self, body: dict[str, Any]) -> None:
        """``freeze {entry}``: freeze ``ID`` or ``ID.t`` / ``ID.v``."""
        self.session.freeze(self._string(body, "entry"))

    def op_unfreeze(self, body: dict[str, Any]) -> None:
        """``unfreeze {entry}``: unfreeze ``ID`` or ``ID.t`` / ``ID.v``."""
        self.session.unfreeze(self._string(body, "entry"))

    def op_insert_block(self, body: dict[str, Any]) -> dict[str, Any]:
        """``insert_block {block, at, prefix?}``: insert a library block at time ``at``; answers
        the instance's name.
        """
        name = self._string(body, "block")
        library = blocks.library()
        if name not in library:
            raise FesincError(f"unknown block {name!r}; the library has: "
                              f"{', '.join(sorted(library)) or 'nothing'}")
        prefix = body.get("prefix") or None
        at = self._fraction(body, "at")
        inst, start = self.session.insert_block_fitting(library[name], at, prefix=prefix)
        return {"instance": inst.name, "at": float(start), "at_text": fraction_text(start),
                "shifted": start != at}

    def op_import_rhubarb(self, body: dict[str, Any]) -> dict[str, Any]:
        """``import_rhubarb {text, name}``: a Rhubarb Lip Sync track (its TSV or JSON text)
        added as viseme block instances, one undo step; answers how many cues."""
        from fesinc.interop.rhubarb import add_visemes, parse_rhubarb, viseme_blocks

        text = self._string(body, "text")
        given = body.get("name")
        name = given if isinstance(given, str) and given else "the track"
        cues, end = parse_rhubarb(text, name)
        model = add_visemes(self.session.model, cues, viseme_blocks(), end=end, source=name)
        self.session.apply_model(f"import {name}", model)
        return {"cues": len(cues), "instances": [i.name for i in
                                                  self.session.model.instances[-len(cues):]]}

    def _variables(self, body: Mapping[str, Any]) -> list[str]:
        names = body.get("variables")
        if not isinstance(names, list) or not names or \
                not all(isinstance(x, str) and x for x in names):
            raise FesincError("field 'variables' must be a non-empty list of 'ID.t' / 'ID.v'")
        return names

    def op_group_domain(self, body: dict[str, Any]) -> dict[str, Any]:
        """``group_domain {variables}``: the exact domain of a common shift of the variables
        (read only): ``{lo, hi, lo_text, hi_text}``, ``null`` for an infinite end."""
        lo, hi = self.session.group_domain(self._variables(body))
        return {"group": {"lo": float_of(lo), "hi": float_of(hi), "lo_text": text_of(lo),
                          "hi_text": text_of(hi)}}

    def op_shift_group(self, body: dict[str, Any]) -> dict[str, Any]:
        """``shift_group {variables, delta}``: move them together, clamped to their group
        domain; answers what was requested, applied and changed."""
        r = self.session.shift_group(self._variables(body), self._fraction(body, "delta"))
        return {"move": _move_json(r)}

    def op_scale_times(self, body: dict[str, Any]) -> dict[str, Any]:
        """``scale_times {cps, anchor, factor}``: retime points about ``anchor`` (refused,
        409 with the conflict, when that breaks a constraint)."""
        cps = body.get("cps")
        if not isinstance(cps, list) or not all(isinstance(x, str) for x in cps):
            raise FesincError("field 'cps' must be a list of control point ids")
        r = self.session.scale_times(cps, self._fraction(body, "anchor"),
                                     self._fraction(body, "factor"))
        return {"move": _move_json(r)}

    def op_add_cps(self, body: dict[str, Any]) -> dict[str, Any]:
        """``add_cps {points: [{parameter, t, v}]}``: paste keys in one step; answers their
        ids as ``selected``."""
        points = body.get("points")
        if not isinstance(points, list) or not points or \
                not all(isinstance(p, dict) for p in points):
            raise FesincError("field 'points' must be a non-empty list of {parameter, t, v}")
        made = self.session.add_cps([(self._string(p, "parameter"), self._fraction(p, "t"),
                                      self._fraction(p, "v")) for p in points])
        return {"selected": made}

    def op_group_why(self, body: dict[str, Any]) -> dict[str, Any]:
        """``group_why {variables, end}``: the constraints that stop a common shift of the
        variables at its ``lo`` / ``hi`` end (read only), as ``why`` answers them."""
        from fesinc.cli import describe_origin

        end = body.get("end")
        if end not in ("lo", "hi"):
            raise FesincError("field 'end' must be 'lo' or 'hi'")
        model = self.session.model
        origins = self.session.group_why(self._variables(body), end)
        return {"why": [{"origin": o, "text": describe_origin(model, o),
                         "cps": list(cps_of_origin(o, model))} for o in origins]}

    def op_why(self, body: dict[str, Any]) -> dict[str, Any]:
        """``why {variable, end}``: the constraints that stop ``variable`` at its ``lo`` /
        ``hi`` end, from certified domains (read only): ``{origin, text, cps}`` each."""
        from fesinc.cli import describe_origin

        var = self._string(body, "variable")
        end = body.get("end")
        if end not in ("lo", "hi"):
            raise FesincError("field 'end' must be 'lo' or 'hi'")
        model = self.session.model
        if var not in model.system.index:
            raise FesincError(f"no variable {var!r}")
        origins = self._proofs(model).why(var, end)
        return {"why": [{"origin": o, "text": describe_origin(model, o),
                         "cps": list(cps_of_origin(o, model))} for o in origins]}

    def _proofs(self, model: Model) -> Any:
        """Certified ``lp`` domains of ``model``: the session's own when they are (they are
        carried over its edits, checked), else computed once per model (seconds at 1000
        points, under the session's lock: the previews would wait)."""
        own = self.session.domains
        if own.backend == "lp" and own.certificates is not None:
            return own
        if self._why_cache is None or self._why_cache[0] is not model:
            self._why_cache = (model, fesinc_domains(model, "lp", certify=True))
        return self._why_cache[1]

    def op_controls(self, body: dict[str, Any]) -> dict[str, Any]:
        """``controls {instance?}``: every instance's controls (read only): value, declared
        range and the values that keep the constraints consistent — a slider's clamp
        (:func:`fesinc.expressions.control_domain`).
        """
        from fesinc.expressions import block_of, control_domain, instance
        from fesinc.model.controls import CONTROLS, spec_of

        model, backend = self.session.model, self.session.backend
        only = body.get("instance")
        chosen = [instance(model, only)] if isinstance(only, str) else list(model.instances)
        out: dict[str, Any] = {}
        for inst in chosen:
            blk = block_of(model, inst)
            entry = {}
            for name in CONTROLS:
                spec, dom = spec_of(blk.controls, name), control_domain(model, inst.name, name,
                                                                        backend)
                entry[name] = {"value": float(inst.control(name)),
                               "range": [float(spec.lo), float(spec.hi)],
                               "domain": None if dom is None else [float(x) for x in dom]}
            out[inst.name] = entry
        return {"controls": out}

    def op_set_controls(self, body: dict[str, Any]) -> None:
        """``set_controls {instance, controls}``: set an instance's controls (``{"intensity":
        1.2}``; one left out is 1), regenerating its constraints in one transaction.
        """
        controls = body.get("controls")
        if not isinstance(controls, dict):
            raise FesincError("field 'controls' must be an object {\"intensity\": 1.2}")
        self.session.set_controls(self._string(body, "instance"),
                                  {str(k): to_fraction(v, str(k)) for k, v in controls.items()})

    def op_preview_controls(self, body: dict[str, Any]) -> dict[str, Any]:
        """``preview_controls {instance, control, value}``: where the points would go if
        the instance's ``control`` were ``value`` (read only: a slider being dragged).

        The value is clamped into the control's domain given the instance's other
        controls (:func:`fesinc.expressions.control_domain`), so the preview is always
        consistent; the answer gives the clamped value and the moved points'
        ``[t, v]``. ``set_controls`` with that value commits the same controls.
        """
        from fesinc.expressions import control_domain, instance, with_controls
        from fesinc.model.controls import CONTROLS

        s = self.session
        inst = instance(s.model, self._string(body, "instance"))
        control = self._string(body, "control")
        if control not in CONTROLS:
            raise FesincError(f"unknown control {control!r}; known: {', '.join(CONTROLS)}")
        dom = control_domain(s.model, inst.name, control, s.backend)
        if dom is None:
            raise FesincError(f"no value of {control} keeps the constraints consistent")
        value = min(max(self._fraction(body, "value"), dom[0]), dom[1])
        values = {name: inst.control(name) for name in CONTROLS}
        values[control] = value
        new = with_controls(s.model, inst.name, values)
        solution = resolve(new, new.strategy, s.backend)
        old = s.model.cp
        moved = sorted(c for c, p in solution.model.cp.items()
                       if c not in old or (p.t, p.v) != (old[c].t, old[c].v))
        return {"value": float(value), "value_text": fraction_text(value),
                "preview": {c: [float(solution.model.cp[c].t), float(solution.model.cp[c].v)]
                            for c in moved}}

    def op_add_requirement(self, body: dict[str, Any]) -> dict[str, Any]:
        """``add_requirement {requirement}``: add a motion requirement given in the file
        format (``{"id", "type": "symmetric" | "max_speed", ...}``); answers its id.
        """
        from fesinc.io.jsonformat import requirement_from_json

        obj = body.get("requirement")
        if not isinstance(obj, dict):
            raise FesincError("field 'requirement' must be a requirement object")
        return {"added": self.session.add_requirement(
            requirement_from_json(obj, source="the requirement"))}

    def op_delete_requirement(self, body: dict[str, Any]) -> None:
        """``delete_requirement {id}``: delete a motion requirement and its rows."""
        self.session.delete_requirement(self._string(body, "id"))

    def op_constraint_forms(self, body: dict[str, Any]) -> dict[str, Any]:
        """``constraint_forms {}``: the forms of the built-in types and the user-defined ones
        of the model and the library (read only), and the model's requirements.
        """
        from fesinc.io.jsonformat import _TypeLookup
        from fesinc.model.constraints import constraint_forms

        model = self.session.model
        lookup = _TypeLookup(model.constraint_types)
        user = []
        for name in lookup.names():
            t = lookup(name)
            if t is not None:
                user.append({"type": t.name, "points": list(t.points),
                             "parameters": [{"name": n, "default": None if d is None
                                             else float(d)} for n, d in t.parameters],
                             "sentence": t.sentence})
        return {"forms": constraint_forms(), "user_types": user,
                "requirements": [{"id": r.id, "type": r.TYPE, "text": r.describe(),
                                  "json": requirement_to_json(r)} for r in model.requirements]}

    def op_delete_instance(self, body: dict[str, Any]) -> None:
        """``delete_instance {name, cascade?}``: delete a block instance."""
        self.session.delete_instance(self._string(body, "name"),
                                     cascade=bool(body.get("cascade")))

    def op_strategy(self, body: dict[str, Any]) -> None:
        """``strategy {order?, value?, seed?}``: set the strategy (each part defaults to the
        current one).
        """
        current = self.session.model.strategy
        order = body.get("order", current.order)
        value = body.get("value", current.value)
        seed = body.get("seed", current.seed)
        orders, values = strategy_lists()
        if not isinstance(order, str) or order not in orders:
            raise FesincError(f"unknown order {order!r}; known: {', '.join(orders)}")
        if not isinstance(value, str) or value not in values:
            raise FesincError(f"unknown value choice {value!r}; known: {', '.join(values)}")
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise FesincError("seed must be an integer")
        self.session.set_strategy(Strategy(order=order, value=value, seed=seed))

    def op_backend(self, body: dict[str, Any]) -> None:
        """``backend {name}``: switch the backend."""
        self.session.set_backend(self._string(body, "name"))

    def op_undo(self, body: dict[str, Any]) -> dict[str, Any]:
        """``undo``: revert the last operation; answers whether there was one."""
        return {"done": self.session.undo()}

    def op_redo(self, body: dict[str, Any]) -> dict[str, Any]:
        """``redo``: replay the last undone operation; answers whether there was one."""
        return {"done": self.session.redo()}

    def op_save(self, body: dict[str, Any]) -> dict[str, Any]:
        """``save``: write the animation to its file; answers the path."""
        if self.session.path is None:
            raise FesincError("this animation has no file yet: use save as")
        self.session.save()
        self.restored = False
        return {"saved": str(self.session.path)}

    def op_save_as(self, body: dict[str, Any]) -> dict[str, Any]:
        """``save_as {path, overwrite?, outside_ok?}``: write to another file and make it the file;
        answers the path.
        """
        target = self.save_as_target(self._string(body, "path"),
                                     outside_ok=bool(body.get("outside_ok")))
        if target.exists() and not body.get("overwrite"):
            raise FileExistsError(str(target))
        old = self.session.path
        self.session.save(target)
        self.restored = False
        if old is not None and old.resolve() != target:
            recovery_path(old).unlink(missing_ok=True)  # its changes now live in target
        return {"saved": str(target)}

    def op_restore(self, body: dict[str, Any]) -> dict[str, Any] | None:
        """``restore {accept}``: take the recovered animation (``accept: true``) or discard it."""
        return self.restore(body)

    def handlers(self) -> dict[str, Handler]:
        """The operations ``POST /api/OP`` accepts: ``OP`` to its ``op_OP`` method."""
        return {name[3:]: getattr(self, name) for name in dir(self) if name.startswith("op_")}

    def run(self, op: str, body: dict[str, Any], since: int | None = None
            ) -> tuple[int, dict[str, Any]]:
        """Apply one operation; the answer always carries the state after it.

        Parameters
        ----------
        op
            The operation's name (a key of :meth:`handlers`).
        body
            Its arguments.
        since
            The version of the state the caller holds: the answer then carries the
            ``delta`` from it (:meth:`update`); ``None``: the whole ``state``.

        Returns
        -------
        tuple
            The HTTP status and the answer (with ``state`` or ``delta``, except for an
            unknown operation and read-only ones).
        """
        handler = self.handlers().get(op)
        if handler is None:
            return 404, {"error": f"unknown operation {op!r}"}
        self.recovery.activity()  # the recovery file waits for a quiet moment
        read_only = op in READ_ONLY
        with self.lock:
            status: int = 200
            out: dict[str, Any] = {}
            if self.offer is not None and op != "restore":
                status, out = 423, {"error": "restore or discard the recovered changes first"}
            else:
                try:
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always")
                        out = handler(body) or {}
                    if caught:  # e.g. a deleted point of a block instance: tell the user
                        out["warnings"] = [str(w.message) for w in caught]
                    if read_only:
                        return status, out  # nothing changed: no new state to draw
                    self.version += 1
                    self._sync_recovery()
                except InconsistentError as exc:
                    status = 409
                    out = {"error": str(exc), "conflict": list(exc.conflict),
                           "conflict_cps": self._conflict_cps(exc.conflict, body),
                           "texts": self._conflict_texts(exc.conflict, body)}
                except FileExistsError as exc:
                    status, out = 409, {"error": f"{exc} exists", "exists": str(exc)}
                except (FesincError, ValueError) as exc:
                    status, out = 400, {"error": " ".join(str(exc).split())}
                except Exception as exc:  # a bug: say so, and still send the true state
                    status, out = 500, {"error": f"internal error: {type(exc).__name__}: {exc}"}
            out.update(self.update(since))
            return status, out

    def _conflict_texts(self, conflict: tuple[str, ...], body: Mapping[str, Any]
                        ) -> dict[str, str]:
        """Sentences for the conflicting origins that are not (yet) in the model: the
        refused constraint itself, or the new version of an edited one."""
        obj = body.get("constraint")
        if not isinstance(obj, dict):
            return {}
        if isinstance(body.get("id"), str):
            obj = {**obj, "id": body["id"]}
        try:
            con = constraint_from_json(obj, self.session.model)
        except (FesincError, ValueError):
            return {}
        return {con.id: f"the new constraint: {con.describe()}"} if con.id in conflict else {}

    def _conflict_cps(self, conflict: tuple[str, ...], body: Mapping[str, Any]) -> list[str]:
        model = self.session.model
        out: dict[str, None] = {}
        for origin in conflict:
            out.update(dict.fromkeys(cps_of_origin(origin, model)))
        obj = body.get("constraint")
        if isinstance(obj, dict):  # the refused constraint itself is not in the model
            with contextlib.suppress(FesincError, ValueError, TypeError):
                out.update(dict.fromkeys(c for c in constraint_from_json(obj, model).cps()
                                         if c in model.cp))
        req = body.get("requirement")
        if isinstance(req, dict):  # a refused requirement: the points its rows would tie
            from fesinc.io.jsonformat import requirement_from_json

            with contextlib.suppress(FesincError, ValueError, TypeError, KeyError):
                for spec in requirement_from_json(req).row_specs(model):
                    out.update(dict.fromkeys(n.rpartition(".")[0] for n, _ in spec.terms))
        return list(out)

    def state(self) -> dict[str, Any]:
        """Everything the page draws, from the session (the only source of truth).

        Returns
        -------
        dict
            The state, of the shape the page's ``state.js`` writes down; entries that did
            not change since the last call are the same objects (:mod:`.snapshot`).
        """
        s = self.session
        path = s.path
        model = s.model
        return {
            "version": self.version,
            "file": path.name if path else model.name or "untitled",
            "path": str(path) if path else None,
            "folder": str(self.root),
            "name": model.name,
            "dirty": self.dirty,
            **self._builder.model_state(s),
            "face": self.face,
            "audio": self.audio.name if self.audio is not None else None,
            "face_model": self.face_model.name if self.face_model is not None else None,
            "recovery": ({"time": self.offer_time, "cps": len(self.offer.control_points),
                          "file_newer": self.offer_older}
                         if self.offer is not None else None),
            "notice": self.offer_error or self.recovery.error,
        }

    def update(self, since: int | None) -> dict[str, Any]:
        """The state for a client that holds version ``since``: ``{"delta": ...}`` from that
        version when it is one of the last few sent, else ``{"state": ...}`` (whole).

        A state that differs from the one last sent under the same version (an operation
        that failed half-way) gets a new version, so that a version always names one state.

        Parameters
        ----------
        since
            The version the client holds (``None``: send the whole state).

        Returns
        -------
        dict
            ``{"delta": d}`` (:func:`fesinc.editor.delta.delta`) or ``{"state": st}``.
        """
        st = self.state()
        last = self._sent.latest()
        if last is not None and last["version"] == self.version and \
                delta(last, st)["changes"] is not None:
            self.version += 1
            st["version"] = self.version
        self._sent.record(st)
        return self._sent.answer(st, since)


# --- the HTTP layer ------------------------------------------------------------------------------

class LocalOnly:
    """ASGI middleware: refuse requests not addressed to this server by a page of its own.

    ``Host`` must be ``127.0.0.1:PORT`` or ``localhost:PORT`` (a DNS-rebinding page
    sends its own host name); an ``Origin``, when present, must be the server's own.
    """

    def __init__(self, app: ASGIApp, port: int) -> None:
        self.app = app
        self.hosts = {f"127.0.0.1:{port}", f"localhost:{port}"}
        self.origins = {f"http://{h}" for h in self.hosts}

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] in ("http", "websocket"):
            headers = {k.decode("latin-1").lower(): v.decode("latin-1")
                       for k, v in scope.get("headers", [])}
            host = headers.get("host", "")
            origin = headers.get("origin")
            why = None
            if host not in self.hosts:
                why = f"refused: Host {host!r} is not this editor"
            elif origin is not None and origin not in self.origins:
                why = f"refused: Origin {origin!r} is not this editor"
            if why is not None:
                if scope["type"] == "http":
                    await PlainTextResponse(why, status_code=403)(scope, receive, send)
                else:
                    await send({"type": "websocket.close", "code": 1008})
                return
        await self.app(scope, receive, send)


SECURITY_HEADERS = {
    "Cache-Control": "no-store",
    "X-Frame-Options": "DENY",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Content-Security-Policy": ("default-src 'self'; img-src 'self' data:; "
                                "frame-ancestors 'none'; base-uri 'none'; form-action 'none'"),
}


def create_app(editor: Editor, *, token: str, port: int) -> Starlette:
    """The Starlette application for ``editor``, answering only on ``127.0.0.1:port``.

    ``GET /?token=T`` serves the page; ``GET /api/state`` and ``POST /api/OP`` (OP
    one of :meth:`Editor.handlers`) answer JSON with the new ``state``;
    ``GET /api/state?since=V`` answers ``{"unchanged": true}`` while the state is still
    version ``V`` (the page polls it, so that two tabs on one editor stay in step).
    """

    def authorised(request: Request) -> bool:
        given = request.headers.get(TOKEN_HEADER) or request.query_params.get("token") or ""
        return hmac.compare_digest(given.encode(), token.encode())

    def guarded(fn: Callable[[Request], Awaitable[Response]]
                ) -> Callable[[Request], Awaitable[Response]]:
        async def wrapper(request: Request) -> Response:
            if not authorised(request):
                return JSONResponse({"error": "missing or wrong token: open the URL that "
                                     "'fesinc edit' printed"}, status_code=403,
                                    headers=SECURITY_HEADERS)
            return await fn(request)
        return wrapper

    async def index(request: Request) -> Response:
        return FileResponse(STATIC / "index.html", headers=SECURITY_HEADERS)

    async def state(request: Request) -> Response:
        since = _version(request.query_params.get("since"))

        def read() -> dict[str, Any]:
            with editor.lock:
                if since is not None and since == editor.version:
                    return {"version": editor.version, "unchanged": True}  # a cheap poll
                answer = editor.update(since)
                whole: dict[str, Any] | None = answer.get("state")
                return answer if whole is None else whole
        return JSONResponse(await run_in_threadpool(read), headers=SECURITY_HEADERS)

    def refuse(status: int, message: str) -> Response:
        return JSONResponse({"error": message}, status_code=status, headers=SECURITY_HEADERS)

    async def operation(request: Request) -> Response:
        op = request.path_params["op"]
        kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if kind != "application/json":
            return refuse(415, f"the request body must be application/json, not "
                          f"{kind or 'untyped'}")
        try:
            raw = await _read_body(request)
            # parsed and bounded outside the session lock: a small body (a drag's preview)
            # at once, a large one in a worker (one thread hop less per preview)
            body = parse_body(raw) if len(raw) <= SMALL_BODY else \
                await run_in_threadpool(parse_body, raw)
        except RequestError as exc:
            return refuse(exc.status, str(exc))
        since = _version(request.headers.get(SINCE_HEADER))

        def timed() -> tuple[int, dict[str, Any], float]:
            started = time.perf_counter()
            status, out = editor.run(op, body, since)
            return status, out, (time.perf_counter() - started) * 1000

        status, out, ms = await run_in_threadpool(timed)
        # the server's share of the page's round trip (the lock wait included)
        return JSONResponse(out, status_code=status,
                            headers={**SECURITY_HEADERS, "Server-Timing": f"run;dur={ms:.1f}"})

    async def audio(request: Request) -> Response:
        if editor.audio is None:
            return refuse(404, "this editor was started without --audio")
        return FileResponse(editor.audio, headers=SECURITY_HEADERS)

    async def face_model(request: Request) -> Response:
        if editor.face_model is None:
            return refuse(404, "this editor was started without --face-model")
        return FileResponse(editor.face_model, media_type="model/gltf-binary",
                            headers=SECURITY_HEADERS)

    routes = [
        Route("/", guarded(index)),
        Route("/api/audio", guarded(audio)),
        Route("/api/face_model", guarded(face_model)),
        Route("/api/state", guarded(state)),
        Route("/api/{op}", guarded(operation), methods=["POST"]),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]
    app = Starlette(routes=routes)
    app.add_middleware(LocalOnly, port=port)
    return app


def _version(text: str | None) -> int | None:
    """A version a client says it holds (``None``: none, or not a version number)."""
    if text is None or not text.isdigit() or len(text) > 18:
        return None
    return int(text)


async def _read_body(request: Request) -> bytes:
    """The body, refused (413) as soon as it is known to exceed :data:`MAX_BODY`: by its
    ``Content-Length`` before reading, else while it streams in."""
    declared = request.headers.get("content-length", "")
    if declared.isdigit() and int(declared[:20]) > MAX_BODY:
        raise RequestError(413, f"the request body is larger than {MAX_BODY} bytes")
    chunks: list[bytes] = []
    size = 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > MAX_BODY:
            raise RequestError(413, f"the request body is larger than {MAX_BODY} bytes")
        chunks.append(chunk)
    return b"".join(chunks)


class LocalServer:
    """The editor served by uvicorn on ``127.0.0.1:port`` (0: a free port), never elsewhere.

    The socket is bound here, before the app is built, so that the Host/Origin
    checks know the real port. :meth:`serve` runs in the calling thread until
    Ctrl+C; :meth:`start` / :meth:`stop` run it in a background thread (tests).
    """

    def __init__(self, editor: Editor, *, port: int = 0, token: str | None = None) -> None:
        import uvicorn

        self.editor = editor
        self.token = token or new_token()
        # IPPROTO_TCP named: asyncio sets TCP_NODELAY only on connections accepted from a
        # socket that says so, and without it every answer (headers, then body) waited
        # about 40 ms for the browser's delayed ACK (Nagle)
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_STREAM, socket.IPPROTO_TCP)
        try:
            self.socket.bind(("127.0.0.1", port))
        except OSError as exc:
            self.socket.close()
            raise FesincError(f"--port {port}: cannot listen on 127.0.0.1:{port}: "
                              f"{exc.strerror or exc}") from None
        self.port: int = self.socket.getsockname()[1]
        # listening from now on: a client given the URL (printed next) before uvicorn has
        # started is queued in the backlog, not refused
        self.socket.listen(128)
        self.app = create_app(editor, token=self.token, port=self.port)
        config = uvicorn.Config(self.app, log_level="warning", lifespan="off",
                                access_log=False)
        self.server = uvicorn.Server(config)
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        """The URL to open, with the per-run token."""
        return f"http://127.0.0.1:{self.port}/?token={self.token}"

    def serve(self) -> None:
        """Serve in the calling thread until interrupted (Ctrl+C); the recovery file is
        then brought up to date."""
        try:
            self.server.run(sockets=[self.socket])
        finally:
            self.editor.recovery.flush()

    def start(self, timeout: float = 10.0) -> LocalServer:
        """Serve in a background thread; return once the server is listening."""
        self._thread = threading.Thread(target=self.serve, name="fesinc-editor", daemon=True)
        self._thread.start()
        waited = 0.0
        while not self.server.started and waited < timeout:
            if not self._thread.is_alive():
                raise FesincError("the editor server stopped while starting")
            threading.Event().wait(0.02)
            waited += 0.02
        return self

    def stop(self) -> None:
        """Stop the background server and close its socket."""
        self.server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=10)
        self.socket.close()


__all__ = ["Editor", "LocalOnly", "LocalServer", "create_app", "new_token", "recovery_path"]
