"""Loading an experiment file: the YAML reader, ``--smoke``, ``--set``, ``--seed`` and
``--only``, then the conversion (gustrun.schema.convert) and the checks
(gustrun.schema.checks), every error collected and raised at once, a line each."""
from __future__ import annotations

import copy
import os
import re
from dataclasses import replace
from typing import Optional

import yaml

from gustrun.schema.checks import check_component_settings, check_semantics
from gustrun.schema.convert import build
from gustrun.schema.spec import Experiment, ExperimentError, file_fields


def _deep_merge(base: dict, override: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, plus: numbers the way YAML 1.2 (and people) write them, so
    ``1e-3`` and ``1e6`` are floats, not strings (YAML 1.1 wants ``1.0e-3``); and a key that
    appears twice in one mapping is an error instead of silently keeping the last."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)
                |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                |[-+]?[0-9][0-9_]*\.[0-9_]*
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


class DuplicateKeyError(yaml.YAMLError):
    def __init__(self, key, mark):
        self.problem = f"duplicate key {key!r} (each key may appear once; remove one)"
        self.problem_mark = mark

    def __str__(self):
        return self.problem


def _construct_mapping(loader, node, deep=False):
    """A mapping whose own keys are distinct. Keys a merge (``<<: *anchor``) brings in may
    be overridden, as YAML defines merges: only the keys written in this mapping count."""
    seen = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise DuplicateKeyError(key, key_node.start_mark)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_yaml(path: str):
    """The YAML document in ``path`` read with :class:`_Loader` (raises yaml.YAMLError)."""
    with open(path) as f:
        return yaml.load(f, Loader=_Loader)


_PATH_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def apply_override(data: dict, assignment: str) -> None:
    """Apply ``--set path.to.field=value`` to the file's data, in place.

    The path is dotted field names with ``[i]`` list indexes
    (``algorithms[0].settings.ou_sigma``); missing mappings on the way are created. The value
    is read as YAML (``0.03``, ``true``, ``[3, 4]``, ``{a: 1}``), so the schema then checks
    its type like any value in the file."""
    path, sep, text = assignment.partition("=")
    if not sep or not path.strip():
        raise ExperimentError(f"--set {assignment!r}: expected path.to.field=value, e.g. "
                              "algorithms[0].settings.ou_sigma=0.03")
    tokens, pos = [], 0
    path = path.strip()
    while pos < len(path):
        if path[pos] == ".":
            pos += 1
        m = _PATH_TOKEN.match(path, pos)
        if not m:
            raise ExperimentError(f"--set {assignment!r}: cannot read the path at {path[pos:]!r}")
        tokens.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    try:
        value = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as e:
        raise ExperimentError(f"--set {assignment!r}: the value is not valid YAML ({e})") from None
    node = data
    for i, token in enumerate(tokens):
        last = i == len(tokens) - 1
        shown = path.split("=")[0]
        if isinstance(token, int):
            if not isinstance(node, list) or not -len(node) <= token < len(node):
                raise ExperimentError(f"--set {shown}: no item [{token}] there "
                                      f"({'a list of ' + str(len(node)) if isinstance(node, list) else 'not a list'})")
        elif not isinstance(node, dict):
            raise ExperimentError(f"--set {shown}: {token!r} is inside a value that is not a mapping")
        if last:
            node[token] = value
        else:
            if isinstance(token, str) and token not in node:
                node[token] = {}
            node = node[token]


def _apply_only(exp: Experiment, only: list[str], err) -> Experiment:
    """The part of the grid that matches every ``--only key=value`` filter (method, level,
    seed)."""
    wanted: dict[str, set[str]] = {}
    for item in only:
        key, sep, value = item.partition("=")
        if not sep or key not in ("method", "level", "seed"):
            err("--only", f"{item!r}: expected method=LABEL, level=L or seed=S")
            return exp
        wanted.setdefault(key, set()).update(v.strip() for v in value.split(","))
    if "level" in wanted:
        levels = [lv for lv in exp.env.wind_levels if str(lv) in wanted["level"]]
        if not levels:
            err("--only level", f"none of {sorted(wanted['level'])} is in env.wind_levels")
        exp = replace(exp, env=replace(exp.env, wind_levels=levels))
    if "seed" in wanted:
        seeds = [sd for sd in exp.seeds if str(sd) in wanted["seed"]]
        if not seeds:
            err("--only seed", f"none of {sorted(wanted['seed'])} is in seeds")
        exp = replace(exp, seeds=seeds)
    if "method" in wanted:
        labels = [m.label for m in exp.methods()]
        unknown = sorted(wanted["method"] - set(labels))
        if unknown:
            err("--only method", f"{unknown} not in this file's methods {labels}")
            return exp
        kept, positions = [], []
        for i, algo in enumerate(exp.algorithms):
            variants = algo.variants
            if variants:
                base = algo.label or algo.name
                variants = [v for v in variants if f"{base}-{v}" in wanted["method"]]
                if variants:
                    kept.append(replace(algo, variants=variants))
                    positions.append(i)
            elif (algo.label or algo.name) in wanted["method"]:
                kept.append(algo)
                positions.append(i)
        exp = replace(exp, algorithms=kept, algorithm_positions=tuple(positions))
    return exp


def load_experiment(path: str, *, smoke: bool = False, check_settings: bool = True,
                    overrides: tuple = (), seeds: Optional[list] = None,
                    only: tuple = ()) -> Experiment:
    """Read, validate and return the experiment in ``path``.

    ``smoke`` applies the file's ``smoke:`` overrides first (gustwind train --smoke); then
    ``overrides``, ``--set path=value`` assignments, change the data, ``seeds`` (``--seed``)
    replaces its seeds and ``only`` (``--only key=value``) keeps part of the grid, so the
    command line has the last word; all are validated like the file itself.
    ``check_settings`` also validates env settings and algorithm settings by building their
    configs (imports RLlib, starts nothing). Raises ExperimentError.
    """
    shown = os.path.relpath(path) if not os.path.isabs(path) or path.startswith(os.getcwd()) else path

    errors: list[str] = []

    def err(where: str, message: str):
        line = f"{shown}: {where}: {message}"
        if line not in errors:  # one fault seen by several grid cells is reported once
            errors.append(line)

    def flush():
        """Raise every error found so far, one line each."""
        if errors:
            if len(errors) == 1:
                raise ExperimentError(errors[0])
            raise ExperimentError(f"{len(errors)} errors:\n" + "\n".join(errors))

    if not os.path.isfile(path):
        raise ExperimentError(f"{shown}: no such experiment file")
    try:
        data = read_yaml(path)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f"line {mark.line + 1}" if mark else "YAML"
        raise ExperimentError(f"{shown}: {line}: not valid YAML ({getattr(e, 'problem', e)})") from None
    if data is None:
        raise ExperimentError(f"{shown}: the file is empty; an experiment needs at least "
                              "algorithms and budget (see experiments/smoke.yaml)")
    if not isinstance(data, dict):
        raise ExperimentError(f"{shown}: the file must be a mapping of {_top_fields()}, got {data!r}")
    if "local" in data:
        raise ExperimentError(f"{shown}: local: the small-budget block is now called smoke: "
                              "(applied with gustwind train --smoke; --local only starts a "
                              "fresh local Ray): rename it")
    if smoke and isinstance(data.get("smoke"), dict):
        block = data["smoke"]
        if "smoke" in block:
            err("smoke.smoke", "unknown field; smoke overrides cannot nest")
        data = _deep_merge({k: v for k, v in data.items() if k != "smoke"}, block)
        data["smoke"] = block
    for assignment in overrides:
        apply_override(data, assignment)
    if seeds:
        data["seeds"] = list(seeds)
    exp = build(Experiment, data, "", err)
    exp = replace(exp, path=path,
                  name=exp.name or os.path.splitext(os.path.basename(path))[0])
    if isinstance(exp.smoke, dict):  # the overrides must be valid fields too
        build(Experiment, {k: v for k, v in exp.smoke.items() if k != "smoke"}, "smoke", err)
    try:
        check_semantics(exp, err)
        flush()
        if only:
            exp = _apply_only(exp, list(only), err)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError):
        if not errors:  # a check tripped over an error it should have reported: a bug
            raise
    flush()
    if check_settings:
        check_component_settings(exp, err)
        flush()
    return exp


def _top_fields() -> str:
    return ", ".join(file_fields(Experiment))
