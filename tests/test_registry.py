"""Backend selection: precedence, config files, unknown names, plugins, lazy solver imports."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from fesinc import backends
from fesinc.backends import registry
from fesinc.backends.base import Capabilities, DomainKind
from fesinc.backends.interval import IntervalBackend
from fesinc.errors import UnknownBackendError, UnsupportedConstraintError
from fesinc.testing.conformance import case

ROOT = Path(__file__).resolve().parent.parent


def test_precedence_argument_env_fesinc_toml_pyproject_default(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert registry.resolve_name(directory=tmp_path) == (backends.default_name(), "default")
    (tmp_path / "pyproject.toml").write_text('[tool.fesinc]\nbackend = "exact"\n')
    name, source = registry.resolve_name(directory=tmp_path)
    assert name == "exact" and "[tool.fesinc]" in source
    (tmp_path / "fesinc.toml").write_text('backend = "interval"\n')
    name, source = registry.resolve_name(directory=tmp_path)
    assert name == "interval" and source.endswith("fesinc.toml")
    monkeypatch.setenv("FESINC_BACKEND", "exact")
    assert registry.resolve_name(directory=tmp_path) == ("exact", "FESINC_BACKEND")
    assert registry.resolve_name("interval", directory=tmp_path) == ("interval", "argument")
    assert backends.get(directory=tmp_path).name == "exact"


def test_options_come_from_the_config_table_and_keywords(tmp_path: Path) -> None:
    (tmp_path / "fesinc.toml").write_text(
        'backend = "interval"\n[backends.interval]\nmax_rounds = 7\n')
    b = backends.get(directory=tmp_path)
    assert isinstance(b, IntervalBackend) and b.max_rounds == 7
    b2 = backends.get(directory=tmp_path, max_rounds=9)
    assert isinstance(b2, IntervalBackend) and b2.max_rounds == 9
    with pytest.raises(UnknownBackendError, match="bad option"):
        backends.get("interval", directory=tmp_path, colour="blue")


def test_unknown_name_lists_every_registered_backend() -> None:
    with pytest.raises(UnknownBackendError) as err:
        backends.get("simplex9000")
    for name in backends.names():
        assert name in str(err.value)


def test_unsupported_model_names_the_backends_that_accept_it() -> None:
    class DifferencesOnly(IntervalBackend):
        capabilities = Capabilities(domain_kind=DomainKind.EXACT,
                                    shapes=IntervalBackend.capabilities.exact_shapes)

    system = case("design_counterexample_speed").system
    with pytest.raises(UnsupportedConstraintError) as err:
        registry.ensure_accepts(DifferencesOnly(), system)
    assert "linear" in str(err.value) and "exact" in err.value.accepting


def test_entry_point_plugin_registers(tmp_path: Path) -> None:
    """A third-party backend declared in the ``fesinc.backends`` group is found by name."""
    pkg = tmp_path / "site"
    (pkg / "myplugin").mkdir(parents=True)
    (pkg / "myplugin" / "__init__.py").write_text(textwrap.dedent("""
        from fesinc.backends.interval import IntervalBackend

        class Plugged(IntervalBackend):
            pass
    """))
    dist = pkg / "myplugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: myplugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[fesinc.backends]\nplugged = myplugin:Plugged\n")
    code = textwrap.dedent("""
        import fesinc.backends as b
        from fesinc.testing.conformance import case, judge
        backend = b.get("plugged")
        assert "plugged" in b.names(), b.names()
        assert judge(case("difference_chain"), backend) == []
        print("ok", backend.name)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={"PYTHONPATH": f"{pkg}:{ROOT}", "PATH": "/usr/bin:/bin"},
                         check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok plugged"


def test_import_fesinc_imports_no_solver() -> None:
    code = textwrap.dedent("""
        import sys
        import fesinc, fesinc.backends
        fesinc.backends.names()
        heavy = [m for m in ("highspy", "ortools", "constraint", "sympy")
                 if m in sys.modules]
        print(",".join(heavy))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""


def test_an_empty_backend_name_is_refused_not_the_default() -> None:
    import pytest

    from fesinc.backends import get
    from fesinc.errors import UnknownBackendError

    with pytest.raises(UnknownBackendError, match="an empty backend name; registered"):
        get("")
