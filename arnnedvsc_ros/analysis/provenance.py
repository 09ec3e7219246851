"""What a bag says about its run: the ``arnnedvsc`` record (source, controller, wall time)
and the recorded parameter set, validated against this version's schema."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from arnnedvsc_ros import params
from arnnedvsc_ros.bag.reader import bag_info
from arnnedvsc_ros.bag.simbag import CUSTOM_PREFIX, RECORD


def parse_parameters(text: str) -> dict[str, Any]:
    """A ``ros__parameters`` YAML text (as stored in a bag) to one flat dict."""
    doc = params.load_yaml(text, "the recorded parameters") or {}
    merged: dict[str, Any] = {}
    for section in doc.values():
        if isinstance(section, dict):
            merged.update(params.flatten(section.get("ros__parameters") or {}))
    merged.pop("use_sim_time", None)
    return merged


def provenance(path: str | Path, info=None
               ) -> tuple[dict[str, str], dict[str, Any] | None, list[str]]:
    """(the ``arnnedvsc`` record, the validated parameter set or None, notes) of a bag."""
    info = info if info is not None else bag_info(path)
    # custom_data holds the newest values (a recorder updates it as the nodes answer); the
    # MCAP record is the fallback for a bag whose metadata.yaml lacks them
    record = dict(info.records.get(RECORD, {}))
    for key, value in info.custom_data.items():
        if key.startswith(CUSTOM_PREFIX):
            record[key[len(CUSTOM_PREFIX):]] = value
    notes: list[str] = []
    values = None
    raw = None
    if record.get("parameters"):
        try:
            raw = parse_parameters(record["parameters"])
        except Exception as exc:  # a damaged record: analyse without, and say so
            notes.append(f"recorded parameters unreadable ({type(exc).__name__}); schema "
                         "defaults used")
    if raw is not None:
        known = {k: v for k, v in raw.items() if k in params.BY_NAME}
        unknown = sorted(set(raw) - set(known))
        if unknown:
            notes.append(f"recorded parameters unknown to this version ignored: "
                         f"{', '.join(unknown)}")
        try:
            values = params.validate(known)
        except params.ParameterError as exc:
            notes.append(f"recorded parameters do not validate ({exc}); defaults used where "
                         "needed")
    return record, values, notes
