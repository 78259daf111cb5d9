"""``fesinc edit``: the command, its errors, and the server it starts (loopback only)."""

from __future__ import annotations

import shutil
import socket
import threading
from pathlib import Path

import httpx2
import pytest
from typer.testing import CliRunner

from fesinc.cli import app
from fesinc.editor import cli as editor_cli
from fesinc.editor.server import Editor, LocalServer
from fesinc.errors import FesincError

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_edit_is_a_fesinc_command() -> None:
    result = CliRunner().invoke(app, ["edit", "--help"])
    assert result.exit_code == 0
    for option in ("--port", "--backend", "--no-browser", "--audio", "--face"):
        assert option in result.output


@pytest.mark.parametrize(("extra", "named"), [((), "nope.json"),
                                              (("--backend", "nope"), "nope"),
                                              (("--audio", "gone.wav"), "gone.wav"),
                                              (("--face", "gone.json"), "gone.json")])
def test_bad_input_is_one_error_line(tmp_path: Path, extra: tuple[str, ...], named: str) -> None:
    target = tmp_path / "smile.json"
    shutil.copy(EXAMPLES / "smile.json", target)
    file = tmp_path / "nope.json" if named == "nope.json" else target
    result = CliRunner().invoke(app, ["edit", str(file), "--no-browser", *extra])
    assert result.exit_code == 2
    lines = [x for x in result.output.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and named in lines[0]


def test_server_binds_loopback_only_and_needs_the_token(tmp_path: Path) -> None:
    target = tmp_path / "smile.json"
    shutil.copy(EXAMPLES / "smile.json", target)
    server = LocalServer(Editor.open(target)).start()
    try:
        host, port = server.socket.getsockname()
        assert host == "127.0.0.1" and port == server.port
        assert server.url == f"http://127.0.0.1:{port}/?token={server.token}"
        assert len(server.token) >= 20
        base = f"http://127.0.0.1:{port}"
        assert httpx2.get(f"{base}/api/state").status_code == 403
        ok = httpx2.get(f"{base}/api/state", headers={"X-Fesinc-Token": server.token})
        assert ok.status_code == 200 and ok.json()["file"] == "smile.json"
        assert httpx2.get(server.url).status_code == 200
        rebinding = httpx2.get(f"{base}/api/state", headers={
            "X-Fesinc-Token": server.token, "Host": f"attacker.example:{port}"})
        assert rebinding.status_code == 403
    finally:
        server.stop()


def test_busy_port_is_a_clear_error(tmp_path: Path) -> None:
    target = tmp_path / "smile.json"
    shutil.copy(EXAMPLES / "smile.json", target)
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(FesincError, match=f"--port {port}"):
            LocalServer(Editor.open(target), port=port)


def test_a_client_given_the_url_before_the_server_runs_is_answered(tmp_path: Path) -> None:
    """``fesinc edit`` prints the URL before uvicorn starts: the socket listens from the
    moment it is bound, so a client that comes at once is queued, not refused."""
    target = tmp_path / "smile.json"
    shutil.copy(EXAMPLES / "smile.json", target)
    server = LocalServer(Editor.open(target))
    early = socket.create_connection(("127.0.0.1", server.port), timeout=5)  # not refused
    try:
        early.sendall(f"GET /api/state HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\n"
                      f"X-Fesinc-Token: {server.token}\r\nConnection: close\r\n\r\n"
                      .encode())
        server.start()
        answer = b""
        while chunk := early.recv(65536):
            answer += chunk
        assert answer.startswith(b"HTTP/1.1 200"), answer[:200]
    finally:
        early.close()
        server.stop()


def test_edit_prints_the_url_and_serves(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "smile.json"
    shutil.copy(EXAMPLES / "smile.json", target)
    started: list[LocalServer] = []
    opened: list[str] = []

    original_serve = LocalServer.serve

    def serve_briefly(self: LocalServer) -> None:
        started.append(self)
        threading.Timer(0.5, lambda: setattr(self.server, "should_exit", True)).start()
        original_serve(self)

    monkeypatch.setattr(LocalServer, "serve", serve_briefly)
    monkeypatch.setattr(editor_cli.webbrowser, "open", opened.append)
    result = CliRunner().invoke(app, ["edit", str(target), "--no-browser"])
    assert result.exit_code == 0, result.output
    assert started and started[0].url in result.output
    assert opened == []
