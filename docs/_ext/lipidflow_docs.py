"""Sphinx extension of the lipidflow docs: the generated reference pages.

- ``reference/config.md`` is written from the config schema (:class:`lipidflow.config.RunConfig`, its tables'
  field annotations and docstrings, and every registered model's parameter declarations) when the build starts,
  so the page cannot drift from what the config layer accepts (tests/docs/test_config_reference.py compares it
  with the JSON schema).
- ``reference/cli.md`` is written from the typer app's commands and parameters (their help strings), so it
  cannot drift from what ``lipidflow --help`` prints. (sphinx-click cannot read typer ≥ 0.20, which carries
  its own click.)
"""
from __future__ import annotations

import types
import typing
from pathlib import Path

import annotated_types as at
import typer
from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from lipidflow.cli import app
from lipidflow.config import InitialSection, RunConfig, initial_config_class, model_config_class
from lipidflow.models import get_model, param_specs, registry


_BOUND_TEXT = ((at.Gt, "gt", "> {}"), (at.Ge, "ge", "≥ {}"), (at.Lt, "lt", "< {}"), (at.Le, "le", "≤ {}"),
               (at.MinLen, "min_length", "length ≥ {}"), (at.MaxLen, "max_length", "length ≤ {}"))


def _num(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _bounds(metadata) -> list[str]:
    out = []
    lengths = {type(m): m for m in metadata if isinstance(m, (at.MinLen, at.MaxLen))}
    if len(lengths) == 2 and lengths[at.MinLen].min_length == lengths[at.MaxLen].max_length:
        metadata = [m for m in metadata if not isinstance(m, (at.MinLen, at.MaxLen))]
        out.append(f"length {lengths[at.MinLen].min_length}")
    for m in metadata:
        for cls, attr, fmt in _BOUND_TEXT:
            if isinstance(m, cls):
                out.append(fmt.format(_num(getattr(m, attr))))
        func = getattr(m, "func", None)
        if getattr(func, "bounds", None):
            out.append(func.bounds)
        if isinstance(m, FieldInfo):
            out += _bounds(m.metadata)
    return out


def _describe(tp) -> tuple[str, list[str]]:
    """(type text, bounds) of an annotation."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Annotated:
        text, inner = _describe(args[0])
        return text, inner + _bounds(args[1:])
    if origin in (typing.Union, types.UnionType):
        parts = [_describe(a) for a in args if a is not type(None)]
        text = " or ".join(p[0] for p in parts)
        return text, [b for p in parts for b in p[1]]
    if origin is typing.Literal:
        return "string", ["one of " + ", ".join(f'"{a}"' if isinstance(a, str) else repr(a) for a in args)]
    if origin is list:
        item, b = _describe(args[0])
        return f"list of {item}", [f"each {x}" for x in b]
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return "table", []
    return {float: "float", int: "integer", bool: "boolean", str: "string"}.get(tp, getattr(tp, "__name__", str(tp))), []


def _default(field: FieldInfo) -> str:
    if field.default_factory is not None:
        return "—"
    d = field.default
    if d is PydanticUndefined:
        return "required"
    if d is None:
        return "unset"
    if isinstance(d, BaseModel):
        return "table"
    if isinstance(d, bool):
        return f"`{str(d).lower()}`"
    if isinstance(d, str):
        return f'`"{d}"`'
    return f"`{d!r}`"


def _cell(text: str) -> str:
    return " ".join((text or "").split()).replace("|", "\\|")


def _tables(model: type[BaseModel], prefix: str):
    """Yield (heading key, model, rows) for a table and its sub-tables; a row is (key, type, default, bounds, doc)."""
    rows, subs = [], []
    for name, f in model.model_fields.items():
        key = f"{prefix}.{name}"
        text, bounds = _describe(f.annotation)
        bounds += _bounds(f.metadata)
        rows.append((key, text, _default(f), "; ".join(bounds), f.description or ""))
        for sub in _submodels(f.annotation):
            subs.append((key + ("[]" if _is_list_of(f.annotation, sub) else ""), sub))
    yield prefix, model, rows
    for key, sub in subs:
        yield from _tables(sub, key)


def _submodels(tp):
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    return [m for a in args for m in _submodels(a)] if origin is not None else []


def _is_list_of(tp, sub) -> bool:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is list:
        return sub in _submodels(args[0])
    return any(_is_list_of(a, sub) for a in args) if origin is not None else False


def _table_md(rows) -> str:
    lines = ["| key | type | default | allowed | description |", "|---|---|---|---|---|"]
    lines += [f"| `{k}` | {_cell(t)} | {_cell(d)} | {_cell(b)} | {_cell(doc)} |" for k, t, d, b, doc in rows]
    return "\n".join(lines) + "\n"


def config_reference() -> str:
    """The Markdown of the configuration reference (every key the config layer accepts)."""
    out = ["(config-reference)=", "# Configuration reference", "",
           "Generated from the config schema when the docs are built: every key `lipidflow run` and `lipidflow "
           "check` accept, with its type, default, allowed values and meaning. Unknown keys are errors. A key "
           "`a.b[].c` is the key `c` of each table in the list `a.b` (TOML's `[[a.b]]`). Values are checked when the config is read "
           "(`lipidflow check CONFIG`); a bad value is one line naming the key, exit code 2.", ""]
    for name, f in RunConfig.model_fields.items():
        if name == "model":
            out += _model_reference()
            continue
        tables = _initial_tables() if name == "initial" else _tables(f.annotation, name)
        for key, model, rows in tables:
            head = f"[[{key[:-2]}]]" if key.endswith("[]") else f"[{key}]"  # TOML's array of tables
            out += [f"## `{head}`", "", _cell(model.__doc__ or ""), "", _table_md(rows)]
    return "\n".join(out)


def _initial_tables():
    """``[initial]``: the V⁰ rows, one row per field name of the registered models (naming the models that have
    it), then the sub-tables of the fields' table form."""
    declared: dict[str, tuple] = {}   # field name -> (its config field, the models declaring it)
    for mname in sorted(registry()):
        for name, f in initial_config_class(mname).model_fields.items():
            if name not in InitialSection.model_fields:
                declared.setdefault(name, (f, []))[1].append(f'"{mname}"')
    (_, base, rows), *_ = _tables(InitialSection, "initial")
    subs = []
    for name, (f, models) in declared.items():
        text, bounds = _describe(f.annotation)
        bounds += [(f.json_schema_extra or {}).get("allowed", "")]   # the range the field declares
        rows.append((f"initial.{name}", text, _default(f), "; ".join(filter(None, bounds)),
                     f"{f.description} Models: {', '.join(models)}."))
        for sub in _submodels(f.annotation):
            subs += list(_tables(sub, f"initial.{name}"))
    yield "initial", base, rows
    yield from subs


def _model_reference() -> list[str]:
    names = ", ".join(f'"{n}"' for n in sorted(registry()))
    out = ["## `[model]`", "",
           "`name` picks the model; the other keys are that model's parameters (declared once, in the model's "
           "module, with the paper's symbol and bounds). A key of another model is an error. Cross-parameter "
           "regimes (paper Table `material_parameter`, eq. `DW_parameter_regime`, eq. `k3_ival`) are checked "
           "after the bounds; see [the models](../models.md).", "",
           "| key | type | default | allowed | description |", "|---|---|---|---|---|",
           f'| `model.name` | string | `"nsh"` | one of {names} | the model |', ""]
    for mname in sorted(registry()):
        cls = get_model(mname)
        out += [f"### `[model]` name = \"{mname}\"", "", _cell((cls.__doc__ or "").strip().split("\n\n")[0]), "",
                "| key | symbol | type | default | allowed | description |", "|---|---|---|---|---|---|"]
        config_cls = model_config_class(mname)
        for s in param_specs(cls.Params):
            f = config_cls.model_fields[s.name]
            text, bounds = _describe(s.type)
            bounds += _bounds(f.metadata)   # the config field carries the declaration's bounds
            out.append(f"| `model.{s.name}` | {_cell(s.symbol)} | {text} | {_default(f)} | {_cell('; '.join(bounds))} | "
                       f"{_cell(s.doc)} |")
        out.append("")
    return out


def cli_reference() -> str:
    """The Markdown of the command-line reference: every command with its help, arguments and options."""
    from typer._click import Context  # typer's own click (typer >= 0.20)

    group = typer.main.get_command(app)
    ctx = Context(group, info_name="lipidflow")
    out = ["(cli-reference)=", "# Command-line reference", "",
           "Generated from the command-line interface when the docs are built (`lipidflow --help` and "
           "`lipidflow COMMAND --help` print the same). Exit codes: 0 success; 2 bad input (one line naming the "
           "key or file, nothing written); 3 numerical failure during a run (outputs and the last good checkpoint "
           "kept); 130 interrupted (checkpointed; continue with `--resume`).", "",
           "```text", group.get_usage(ctx).strip(), "```", "", _options_md(group.params, ctx)]
    for name, cmd in group.commands.items():
        sub = Context(cmd, info_name=name, parent=ctx)
        out += [f"## `lipidflow {name}`", "", (cmd.help or "").strip(), "", "```text",
                cmd.get_usage(sub).strip(), "```", "", _options_md(cmd.params, sub)]
    return "\n".join(out)


def _options_md(params, ctx) -> str:
    rows = [p.get_help_record(ctx) for p in params]
    rows = [r for r in rows if r is not None]
    if not rows:
        return ""
    lines = ["| argument / option | description |", "|---|---|"]
    lines += [f"| `{_cell(a)}` | {_cell(b)} |" for a, b in rows]
    return "\n".join(lines) + "\n"


def _write(target: Path, text: str) -> None:
    if not target.is_file() or target.read_text() != text:  # unchanged: no rebuild
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text)


def _write_generated(app_) -> None:
    _write(Path(app_.srcdir) / "reference" / "config.md", config_reference())
    _write(Path(app_.srcdir) / "reference" / "cli.md", cli_reference())


def setup(app_):
    app_.connect("builder-inited", _write_generated)
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}


class GalleryOrder:
    """sphinx-gallery's ``within_subsection_order``: the examples from the first run to the analysis of many."""

    ORDER = ["plot_relaxation.py", "plot_four_models.py", "plot_sweep.py", "plot_restart.py", "plot_pandas.py"]

    def __init__(self, src_dir):
        self.src_dir = src_dir

    def __call__(self, filename: str):
        return (self.ORDER.index(filename) if filename in self.ORDER else len(self.ORDER), filename)

    def __repr__(self) -> str:
        return "GalleryOrder"
