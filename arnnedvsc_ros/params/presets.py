"""YAML presets: reading ``ros__parameters`` files as the nodes see them, ``--set`` values,
and writing a preset back."""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from arnnedvsc_ros import limits
from arnnedvsc_ros.core.loops.robot_scales import DERIVED
from arnnedvsc_ros.params.param import ALL_NODES, ParameterError
from arnnedvsc_ros.params.rules import validate
from arnnedvsc_ros.params.schema import BY_NAME


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested YAML dicts to dotted ROS parameter names, as rcl's YAML parser does."""
    out: dict[str, Any] = {}
    for key, val in tree.items():
        name = f"{prefix}{key}"
        if isinstance(val, Mapping):
            out.update(flatten(val, name + "."))
        else:
            out[name] = val
    return out


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last one
    silently) and reads ``1e-3`` as the number rcl's parser makes of it, not a string.
    Merge keys (``<<: *anchor``) work as in YAML 1.1: a key given beside one overrides it."""

    def construct_mapping(self, node, deep=False):
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # resolved by SafeConstructor.flatten_mapping below
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r} (first at line {seen[key] + 1})",
                    key_node.start_mark)
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)$"),
    list("-+0123456789."))


def load_yaml(text: str, what: str = "YAML") -> Any:
    """YAML text as every reader of the package reads it (:class:`StrictLoader`), within
    :mod:`~arnnedvsc_ros.limits` (LimitError, before any work on it)."""
    limits.check_yaml(text, what)
    return yaml.load(text, Loader=StrictLoader)  # a SafeLoader subclass: no object tags


def read_yaml_mapping(path: Path, name: str, what: str, shape: str) -> Mapping[str, Any]:
    """A YAML file that must hold a mapping; errors name ``name`` (the option) and the file."""
    try:
        size = path.stat().st_size  # a FIFO would block read_text, a huge file fill memory
        if not path.is_file():
            raise limits.LimitError(f"the {what} is not a regular file")
        if size > limits.MAX_YAML_BYTES:
            raise limits.LimitError(f"a {what} of {size} bytes; at most "
                                    f"{limits.MAX_YAML_BYTES} bytes")
        doc = load_yaml(path.read_text(), f"the {what}")
    except limits.LimitError as exc:
        raise ParameterError(name, str(path), str(exc)) from None
    except yaml.MarkedYAMLError as exc:  # one line: what and where
        where = exc.problem_mark
        at = f" at line {where.line + 1}, column {where.column + 1}" if where else ""
        raise ParameterError(name, str(path), f"cannot read the {what}: {exc.problem}{at}"
                             ) from None
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(name, str(path), f"cannot read the {what}: {exc}") from None
    if not isinstance(doc, Mapping):
        raise ParameterError(name, str(path), f"a {what} is {shape}")
    return doc


def section_nodes(section: str) -> frozenset[str] | None:
    """The nodes a ``ros__parameters`` section applies to, as rcl matches node names
    (``/**``, ``controller``, ``/robot1/controller``, ``/**/controller``); None if none."""
    last = section.strip("/").split("/")[-1]
    if last in ("**", "*"):
        return ALL_NODES
    return frozenset({last}) if last in ALL_NODES else None


def read_preset(path: str | Path) -> dict[str, Any]:
    """Read a ``ros__parameters`` YAML file into one flat dict of parameter values.

    The offline tools run every node's part at once, so the file must give every node the
    same values, as the nodes would see them: a section that matches no node, a value that
    two nodes using the parameter would see differently (two sections, or one section and
    the default), or one given in a section of a node that does not use it, is an error
    naming the parameter and the sections; put such a value once under ``/**``.
    ``use_sim_time`` and other ROS-owned names are dropped. Values are not validated here.
    """
    path = Path(path)
    doc = read_yaml_mapping(path, "--config", "YAML preset",
                            "a mapping of node names to {ros__parameters: ...}")
    views: dict[str, dict[str, tuple[Any, str]]] = {n: {} for n in ALL_NODES}
    given: dict[str, tuple[Any, str]] = {}
    for section, body in doc.items():
        if not isinstance(body, Mapping) or "ros__parameters" not in body:
            raise ParameterError("--config", str(path), f"section '{section}' has no "
                                 "ros__parameters")
        targets = section_nodes(str(section))
        if targets is None:
            raise ParameterError("--config", str(path), f"section '{section}' matches no node "
                                 f"(one of {', '.join(sorted(ALL_NODES))}, or /** for all)")
        for name, value in flatten(body["ros__parameters"] or {}).items():
            p = BY_NAME.get(name)
            if p is not None and targets is not ALL_NODES and not targets & p.nodes:
                raise ParameterError(name, value, f"set in section '{section}', whose node "
                                     f"does not use it (used by {', '.join(sorted(p.nodes))});"
                                     " put it under /** or that node's section")
            for n in targets:  # later sections win for a node, as in rcl
                views[n][name] = (value, str(section))
            given[name] = (value, str(section))
    for name in given:
        p = BY_NAME.get(name)
        if p is None:
            continue  # unknown names: validate() refuses them, by name
        seen = {n: views[n].get(name, (p.default, "the default")) for n in sorted(p.nodes)}
        if len({repr(v) for v, _ in seen.values()}) > 1:
            told = "; ".join(f"{n} gets {v!r} ({src})" for n, (v, src) in seen.items())
            raise ParameterError(name, given[name][0], f"the nodes would disagree: {told}; "
                                 "put it once under /**")
    merged = {name: v for name, (v, _) in given.items()}
    merged.pop("use_sim_time", None)
    return merged


def parse_set(items: Iterable[str]) -> dict[str, Any]:
    """``NAME=VALUE`` strings (VALUE in YAML syntax) to a dict."""
    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise ParameterError(item, item, "--set takes NAME=VALUE")
        try:
            out[name.strip()] = load_yaml(text, "the value")
        except limits.LimitError as exc:
            raise ParameterError(name.strip(), text, str(exc)) from None
        except yaml.YAMLError as exc:
            # the parser's problem says what (e.g. "expected ',' or ']'"), without its dump
            why = " ".join(str(getattr(exc, "problem", None) or exc).split())
            raise ParameterError(name.strip(), text, f"not a YAML value ({why}); e.g. "
                                 "arnn.eta=[0.1,0.1,0.1,0.1] or dvsc.c1=0.8") from None
    return out


def load(config: str | Path | None = None, overrides: Mapping[str, Any] | None = None
         ) -> dict[str, Any]:
    """Defaults, then a preset file, then overrides; validated."""
    values: dict[str, Any] = {}
    if config is not None:
        values.update(read_preset(config))
    values.update(overrides or {})
    clean = validate(values)
    _check_derived_given(values, clean)
    return clean


def _check_derived_given(given: Mapping[str, Any], clean: Mapping[str, Any]) -> None:
    """robot.gains derived computes a derived setting left at its schema default, so one
    given at that default (``robot.learning_noise_level: [0, 0]`` to turn it off) would be
    derived instead: refused, naming the relative parameter that says it."""
    if clean["robot.gains"] != "derived":
        return
    for name, rel in DERIVED.items():
        if name in given and clean[name] == BY_NAME[name].default:
            raise ParameterError(name, given[name], f"is its default, which robot.gains "
                                 f"derived replaces by the derived value; set {rel} instead "
                                 "(0 turns it off), or robot.gains explicit",
                                 {"robot.gains": "derived"})


def to_preset(values: Mapping[str, Any], node: str = "/**") -> str:
    """A ``ros__parameters`` YAML text holding ``values`` (flat names), loadable by every node."""
    return yaml.safe_dump({node: {"ros__parameters": dict(values)}}, sort_keys=False)
