"""MkDocs hook: the generated reference pages and the benchmark figures.

A page holding `<!-- reference: cli -->` gets every command and flag of the `hindsight`
parsers; `<!-- reference: config -->` every field of the run config, read from its dataclasses
(type, default, allowed values, docstring). Both are rebuilt at every build from the code, so
they cannot drift from it. The PNGs of `benchmarks/results/` are served under `results/`.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import types
import typing
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

MARK = "<!-- reference: {} -->"
END = "<!-- end reference -->"


# --- command line -------------------------------------------------------------------------


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The parser's subcommands by name, in the order they were added."""
    found: dict[str, argparse.ArgumentParser] = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            found.update(action.choices)
    return found


def command_help(parser: argparse.ArgumentParser) -> dict[str, str]:
    helps: dict[str, str] = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps.update({c.dest: c.help or "" for c in action._choices_actions})
    return helps


def flags_of(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    return [
        a
        for a in parser._actions
        if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))
    ]


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _usage(action: argparse.Action) -> str:
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`" + (" ..." if action.nargs == "+" else "")
    names = ", ".join(action.option_strings)
    if action.nargs == 0:
        return f"`{names}`"
    metavar = action.metavar or (
        "{" + ",".join(map(str, action.choices)) + "}" if action.choices else action.dest.upper()
    )
    return f"`{names} {metavar}`"


def _default(action: argparse.Action) -> str:
    if action.nargs == 0 or action.default in (None, [], argparse.SUPPRESS):
        return ""
    return f"`{action.default}`"


def cli_markdown(parser: argparse.ArgumentParser, level: int = 2) -> str:
    """One section per command: its help, then a table of its arguments and flags."""
    lines: list[str] = []
    helps = command_help(parser)
    for name, sub in subcommands(parser).items():
        lines += [f"{'#' * level} `{parser.prog} {name}`", ""]
        text = sub.description or helps.get(name, "")
        if text:
            lines += [_cell(text), ""]
        nested = subcommands(sub)
        actions = flags_of(sub)
        if actions and any(_default(a) for a in actions):
            lines += ["| argument | default | meaning |", "|---|---|---|"]
            lines += [f"| {_usage(a)} | {_default(a)} | {_cell(a.help or '')} |" for a in actions]
            lines.append("")
        elif actions:  # train's flags default to the config's values (config reference)
            lines += ["| argument | meaning |", "|---|---|"]
            lines += [f"| {_usage(a)} | {_cell(a.help or '')} |" for a in actions]
            lines.append("")
        if nested:
            lines.append(cli_markdown(sub, level + 1))
    return "\n".join(lines)


# --- config -------------------------------------------------------------------------------


def _strip(hint: Any) -> tuple[Any, list[Any]]:
    """(the type without `Annotated`, its metadata)."""
    if typing.get_origin(hint) is typing.Annotated:
        base, *meta = typing.get_args(hint)
        return base, meta
    return hint, []


def _type_name(hint: Any) -> str:
    if typing.get_origin(hint) is typing.Literal:
        return type(typing.get_args(hint)[0]).__name__
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return " | ".join(_type_name(a) for a in typing.get_args(hint))
    if hint is type(None):
        return "None"
    args = typing.get_args(hint)
    name = getattr(hint, "__name__", None) or str(hint).replace("typing.", "")
    if args and typing.get_origin(hint) is not None:
        origin = typing.get_origin(hint)
        inner = ", ".join("..." if a is Ellipsis else _type_name(a) for a in args)
        return f"{getattr(origin, '__name__', str(origin))}[{inner}]"
    return str(name)


def _literals(hint: Any) -> list[Any]:
    """The values of a Literal type, also inside an Optional; else empty."""
    if typing.get_origin(hint) is typing.Literal:
        return list(typing.get_args(hint))
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return [v for a in typing.get_args(hint) for v in _literals(a)]
    return []


def _rule_words(rule: Any) -> str:
    """A field rule in words: its own description where it has one, else the first sentence
    of its docstring and the values it was given."""
    if hasattr(rule, "describe"):
        return str(rule.describe())
    if hasattr(rule, "doc"):
        return str(rule.doc).rstrip(".")
    text = (type(rule).__doc__ or type(rule).__name__).split("\n\n")[0]
    text = " ".join(text.split()).split("; ")[0].split(" (")[0].split(", `")[0].rstrip(".")
    given = [str(v) for v in vars(rule).values() if isinstance(v, str) and v]
    return text + (f": {', '.join(given)}" if given else "")


def _allowed(base: Any, meta: list[Any]) -> str:
    """What the field may hold, in words: the values of a Literal, the rules of its metadata."""
    words = [_rule_words(m) for m in meta]
    values = _literals(base)
    if values:
        words.insert(0, "one of " + ", ".join(f"`{v}`" for v in values))
    return "; ".join(words)


def _sections(hint: Any) -> list[type]:
    """The dataclasses a field's type holds: one for a section, several for a union."""
    base, _ = _strip(hint)
    options = (
        typing.get_args(base)
        if typing.get_origin(base) in (typing.Union, types.UnionType)
        else (base,)
    )
    return [o for o in options if isinstance(o, type) and dataclasses.is_dataclass(o)]


Row = tuple[str, str, str, str, str]
"""(key, type, default, allowed values, docstring) of one config field."""


def section_list(cls: type, prefix: str = "") -> list[tuple[str, type]]:
    """(key prefix, dataclass) of `cls` and of every section below it, depth first; a field
    that may hold one of several sections (a union) lists each of them under its key."""
    found = [(prefix, cls)]
    hints = typing.get_type_hints(cls, include_extras=True)
    for f in dataclasses.fields(cls):
        for section in _sections(hints[f.name]):
            found += section_list(section, prefix + f.name + ".")
    return found


def own_rows(cls: type, prefix: str = "") -> list[Row]:
    """The rows of the fields of `cls` that are not sections, keyed `prefix + name`."""
    from hindsight.config.build import field_docs

    hints = typing.get_type_hints(cls, include_extras=True)
    docs = field_docs(cls)
    instance = cls()
    rows: list[Row] = []
    for f in dataclasses.fields(cls):
        if _sections(hints[f.name]):
            continue
        base, meta = _strip(hints[f.name])
        default = repr(getattr(instance, f.name))
        doc = docs.get(f.name, "")
        rows.append((prefix + f.name, _type_name(base), default, _allowed(base, meta), doc))
    return rows


def config_rows(cls: type) -> list[Row]:
    """Every field of `cls` and of its sections (`section.field`), depth first."""
    return [row for prefix, section in section_list(cls) for row in own_rows(section, prefix)]


def _summary(cls: type) -> str:
    """The first paragraph of a dataclass's own docstring (not the generated signature)."""
    doc = cls.__dict__.get("__doc__") or ""
    if doc.startswith(cls.__name__ + "("):
        return ""
    return " ".join(doc.split("\n\n")[0].split())


def config_markdown() -> str:
    """One section per config dataclass: what it is, then a table of its fields."""
    from hindsight.config import TrainConfig

    lines: list[str] = []
    for prefix, cls in section_list(TrainConfig):
        rows = own_rows(cls, prefix)
        if not rows:
            continue
        title = f"`{prefix.rstrip('.')}` ({cls.__name__})" if prefix else "Top-level fields"
        summary = _summary(cls)
        lines += [f"## {title}", ""]
        lines += [f"Fields of `{cls.__name__}`" + (f": {summary}" if summary else "."), ""]
        lines += ["| field | type | default | meaning |", "|---|---|---|---|"]
        for key, kind, default, allowed, doc in rows:
            meaning = _cell(doc) + (f" *Allowed:* {_cell(allowed)}." if allowed else "")
            lines.append(f"| `{key}` | {_cell(kind)} | `{_cell(default)}` | {meaning} |")
        lines.append("")
    return "\n".join(lines)


def generated(kind: str) -> str:
    if kind == "cli":
        from hindsight.cli import build_parser

        return cli_markdown(build_parser())
    if kind == "config":
        return config_markdown()
    raise ValueError(f"unknown reference {kind!r}")


# --- mkdocs hooks -------------------------------------------------------------------------


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """The marker, and what stands between it and `<!-- end reference -->` (a note for
    readers of the source), become the generated reference."""
    for kind in ("cli", "config"):
        start = markdown.find(MARK.format(kind))
        if start < 0:
            continue
        end = markdown.find(END, start)
        end = start + len(MARK.format(kind)) if end < 0 else end + len(END)
        markdown = markdown[:start] + generated(kind) + markdown[end:]
    return markdown


def on_files(files: Any, config: Any) -> Any:
    """The benchmark figures, served as `results/NAME.png` (and `results/her_paper/...`)."""
    from mkdocs.structure.files import File

    results = ROOT / "benchmarks"
    for png in sorted((results / "results").rglob("*.png")):
        path = png.relative_to(results).as_posix()
        if "/runs/" not in path:
            files.append(File(path, str(results), config["site_dir"], config["use_directory_urls"]))
    return files
