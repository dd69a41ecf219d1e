"""The documentation site builds with `--strict` (no broken link, no missing reference), its
generated references hold every command line flag and every config field, and the commands
written in the README and the guides use only flags that exist."""

from __future__ import annotations

import argparse
import html
import importlib.util
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from hindsight.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
GUIDES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def reference_module():
    spec = importlib.util.spec_from_file_location(
        "docs_reference", ROOT / "docs/hooks/reference.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def commands() -> dict[str, argparse.ArgumentParser]:
    """Every `hindsight` command and nested command by its words ("train", "tune run")."""
    ref = reference_module()
    found, todo = {}, [("", build_parser())]
    while todo:
        prefix, parser = todo.pop()
        for name, sub in ref.subcommands(parser).items():
            found[f"{prefix}{name}"] = sub
            todo.append((f"{prefix}{name} ", sub))
    return found


def flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings if s not in ("-h", "--help")}


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-4000:]
    return out


def page_text(site: Path, page: str) -> str:
    raw = (site / page / "index.html").read_text()
    return html.unescape(re.sub(r"<[^>]+>", " ", raw))


@pytest.mark.slow
def test_the_cli_reference_holds_every_command_and_flag(site):
    text = page_text(site, "reference/cli")
    for words, parser in commands().items():
        assert f"hindsight {words}" in text, words
        for flag in flags(parser):
            assert re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", text), (words, flag)


@pytest.mark.slow
def test_the_config_reference_holds_every_field_with_its_default(site):
    from hindsight.config import TrainConfig

    text = page_text(site, "reference/config")
    for key, _, default, _, _ in reference_module().config_rows(TrainConfig):
        assert re.search(rf"(?<![\w.]){re.escape(key)}(?![\w.])", text), key
        assert " ".join(default.split()) in text, (key, default)


@pytest.mark.slow
def test_the_api_page_leads_with_the_replay_component(site):
    text = page_text(site, "reference/api")
    assert text.index("her_replay") < text.index("Training and loading")
    assert "sample_torch" in text and "add_episode" in text


def written_commands() -> list[tuple[str, list[str]]]:
    """(where, argv after `hindsight`) of each `hindsight ...` line in the README and guides."""
    found = []
    for path in GUIDES:
        text = path.read_text().replace("\\\n", " ")
        for line in text.splitlines():
            for match in re.finditer(
                r"(?:^|[`\s/])hindsight ((?:train|eval|plot|video|presets|tune)\b[^`#|]*)", line
            ):
                try:
                    argv = shlex.split(match.group(1))
                except ValueError:
                    continue
                found.append((path.name, argv))
    return found


def test_the_commands_in_the_readme_and_guides_use_flags_that_exist():
    known = commands()
    written = written_commands()
    assert len(written) > 10, written
    for where, argv in written:
        words = (
            argv[0]
            if not (len(argv) > 1 and f"{argv[0]} {argv[1]}" in known)
            else f"{argv[0]} {argv[1]}"
        )
        allowed = flags(known[words]) | {"-h", "--help"}
        for word in argv:
            flag = word.split("=")[0]
            if re.fullmatch(r"--?[a-z][\w-]*", flag):
                assert flag in allowed, (
                    f"{where}: `hindsight {' '.join(argv)}` uses {flag}, which {words} lacks"
                )


def test_readme_and_docs_speak_to_users():
    """No issue numbers or accounts of the work outside the measurement log: not in the docs,
    the package, the benchmarks, the examples or the tests."""
    code = [
        p for name in ("hindsight", "benchmarks", "examples") for p in (ROOT / name).rglob("*.py")
    ]
    tests = [p for p in (ROOT / "tests").rglob("*.py") if p.name != "test_docs.py"]
    for path in [*GUIDES, *code, *tests]:
        if path.name == "lab-notes.md":
            continue
        found = re.search(r"[Ii]ssue [0-9]+|[Tt]he issue\b|SIGSTOP", path.read_text())
        assert found is None, (path, found)


def test_the_readme_is_a_front_door_of_at_most_200_lines():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200
