"""Every config key, derived from the parameter classes themselves.

A section of the TOML is made of the annotated fields (``usvjax.fields``) of one or more classes:
traced ``NamedTuple`` pytrees that end up in ``usvjax.simulate.Params`` (sweepable, never
recompiled), structural dataclasses that end up in ``usvjax.simulate.Structure`` (a new value
compiles a new variant) and the run settings of ``_settings``. Defaults, range checks, units and
docs are read from those classes, so adding a traced parameter is one annotated field in its
class. ``FIELDS`` is the resulting table: the public contract that the README documents.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from ..controller import CONTROLLERS, ControllerOptions, Gains, PaperController, controller_class
from ..fields import FieldInfo, Spec, fields_of, spec
from ..metrics import MetricParams
from ..model import (
    VESSELS,
    ActuatorParams,
    CurrentParams,
    CurrentSpec,
    DisturbanceParams,
    DisturbanceSpec,
    PaperVessel,
    PlantFactors,
    VesselParams,
    WaveParams,
    WaveSpec,
    WindParams,
    WindSpec,
)
from ..reference import REFERENCES
from ..simulate import InitialOffset, Params, Structure
from ._settings import RecordSettings, RunSettings, StudySettings


@dataclasses.dataclass(frozen=True)
class Field:
    """One config key: Python ``kind``, ``default``, whether it is ``traced``, its range ``check``
    (returns a problem or None), allowed ``choices``, ``unit`` and ``doc``; ``variant`` marks the
    structural keys that ``[sweep.variants]`` can sweep; ``hidden_default`` keys (added after the
    first release, whose default reproduces the earlier results bit for bit) are left out of the
    canonical config while at their default, so earlier studies keep their config hash."""

    kind: type
    default: Any
    traced: bool = False
    check: Callable[[Any], str | None] | None = None
    choices: tuple | None = None
    doc: str = ""
    unit: str = ""
    variant: bool = False
    hidden_default: bool = False


@dataclasses.dataclass(frozen=True)
class Source:
    """Fields of ``cls`` (all annotated ones, or only ``names``) as keys of one section."""

    cls: type
    names: tuple[str, ...] | None = None
    traced: bool = False
    variant: bool = False  # structural choices that can be swept as variants


SECTIONS: dict[str, tuple[Source, ...]] = {
    "simulation": (Source(Structure, ("dt", "duration", "dtype")), Source(RunSettings),
                   Source(Params, ("divergence_bound",), traced=True)),
    "options": (Source(ControllerOptions, variant=True),),
    # "reference": the kind and the fields of each reference class (below)
    "vessel": (Source(VesselParams, traced=True),),
    "plant": (Source(PlantFactors, traced=True),),
    "controller": (Source(Gains, traced=True),),
    "disturbance": (Source(DisturbanceSpec, variant=True), Source(DisturbanceParams, traced=True)),
    "current": (Source(CurrentSpec, variant=True), Source(CurrentParams, traced=True)),
    "wind": (Source(WindSpec, variant=True), Source(WindParams, traced=True)),
    "waves": (Source(WaveSpec, variant=True), Source(WaveParams, traced=True)),
    "actuator": (Source(ActuatorParams, traced=True),),
    "initial": (Source(InitialOffset, traced=True),),
    "metrics": (Source(MetricParams, traced=True),),
    "record": (Source(RecordSettings),),
    "study": (Source(StudySettings),),
}

PARAMS_FIELDS: dict[str, str] = {
    "vessel": "nominal", "plant": "scale", "disturbance": "disturbance",
    "actuator": "actuator", "initial": "initial", "metrics": "observer",
}
"""Which field of ``Params`` each traced section fills (``simulation.divergence_bound`` is
``Params.divergence_bound``; ``[plant]`` factors are combined, see ``PlantFactors.combined``;
``Params.gains`` holds the ``Params`` of the controller in use, from its own section;
``Params.env`` the sea's, from ``SEA_SECTIONS``, when a sea kind is on)."""

SEA_SECTIONS: tuple[str, ...] = ("current", "wind", "waves")
"""The sections of the sea (``usvjax.model.SeaParams`` fields, ``usvjax.model.Sea`` kinds)."""


def _field(info: FieldInfo, traced: bool, variant: bool = False) -> Field:
    s = info.spec
    return Field(info.kind, info.default, traced, s.check, s.choices, s.doc, s.unit, variant and bool(s.choices),
                 s.hidden_default)


def _reference_fields() -> tuple[dict[str, Field], dict[str, tuple[str, ...]], dict[str, dict[str, Any]]]:
    """``reference.kind`` plus the union of the reference classes' fields. A name's default in
    the table is that of the first class that has it; ``REFERENCE_DEFAULTS`` holds each kind's
    own defaults, applied when that kind is selected."""
    table = {"reference.kind": _field(
        FieldInfo("kind", str, next(iter(REFERENCES)), spec(doc="reference trajectory", choices=tuple(REFERENCES))),
        traced=False, variant=True)}
    keys, defaults = {}, {}
    for kind, cls in REFERENCES.items():
        infos = fields_of(cls)
        keys[kind] = tuple(f.name for f in infos)
        defaults[kind] = {f.name: f.default for f in infos}
        for f in infos:
            table.setdefault(f"reference.{f.name}", _field(f, traced=False))
    return table, keys, defaults


def _controller_kind(v):
    if v in CONTROLLERS or ":" in v:
        return None  # a user's "package.module:Name" is imported (and checked) when resolved
    return f"must be one of {sorted(CONTROLLERS)} or 'package.module:ClassName'"


# fields.check_text reads a check's ``text`` attribute (mypy does not know function attributes)
_controller_kind.text = f"{', '.join(f'`{k}`' for k in CONTROLLERS)} or `package.module:Name`"  # type: ignore[attr-defined]

KIND_FIELD = Field(str, PaperController.name, check=_controller_kind, variant=True, hidden_default=True,
                   doc="the controller: a built-in name or a user's class 'package.module:Name'")


def controller_section(cls) -> str:
    """The config section of a controller's keys: ``controller`` for the paper's (its options are
    in ``[options]``), ``controller.<name>`` for every other one."""
    return "controller" if cls is PaperController else f"controller.{cls.name}"


def controller_fields(cls) -> dict[str, Field]:
    """The keys of one controller class: its structural options (the dataclass's own annotated
    fields; the paper's are ``[options]``) and its traced ``Params``."""
    sec = controller_section(cls)
    out = {}
    if cls is not PaperController:
        out.update({f"{sec}.{f.name}": _field(f, traced=False, variant=True) for f in fields_of(cls)})
    out.update({f"{sec}.{f.name}": _field(f, traced=True) for f in fields_of(cls.Params)})
    return out


VESSEL_KIND_FIELD = Field(str, PaperVessel.name, choices=tuple(VESSELS), variant=True, hidden_default=True,
                         doc="the plant's equations of motion: the paper's eq. (1) or a vessel of the library")


def vessel_fields(cls) -> dict[str, Field]:
    """The traced coefficients of one vessel class, in ``[vessel.<name>]``."""
    return {f"vessel.{cls.name}.{f.name}": _field(f, traced=True) for f in fields_of(cls.Params)}


def kind_defaults(values: dict) -> dict:
    """The config values the selected vessel changes (``Vessel.defaults``)."""
    return dict(VESSELS[values.get("vessel.kind", PaperVessel.name)].defaults)  # type: ignore[attr-defined]  # a vessel class has ``defaults``


def fields_for(kinds) -> dict[str, Field]:
    """``FIELDS`` plus the keys of the user controllers among ``kinds`` (``"package.module:Name"``,
    imported here). Raises ``ValueError`` (one line) for a class that cannot be used."""
    extra = {}
    for kind in kinds:
        if kind not in CONTROLLERS:
            extra.update(controller_fields(controller_class(kind)))
    return {**FIELDS, **extra} if extra else FIELDS


def _build() -> dict[str, Field]:
    table: dict[str, Field] = {}
    for section, sources in SECTIONS.items():
        for src in sources:
            for info in fields_of(src.cls):
                if src.names is None or info.name in src.names:
                    table[f"{section}.{info.name}"] = _field(info, src.traced, src.variant)
        if section == "options":
            table.update(_REF_TABLE)
        if section == "vessel":
            table["vessel.kind"] = VESSEL_KIND_FIELD
            for cls in VESSELS.values():
                table.update(vessel_fields(cls))
        if section == "controller":
            table["controller.kind"] = KIND_FIELD
            for cls in CONTROLLERS.values():
                if cls is not PaperController:
                    table.update(controller_fields(cls))
    return table


_REF_TABLE, REFERENCE_KEYS, _KIND_DEFAULTS = _reference_fields()
REFERENCE_DEFAULTS: dict[str, dict[str, Any]] = {
    kind: {k: v for k, v in d.items() if v != _REF_TABLE[f"reference.{k}"].default}
    for kind, d in _KIND_DEFAULTS.items()
}
"""Per reference kind, its defaults that differ from the table's (set when the kind is chosen)."""

FIELDS: dict[str, Field] = _build()
TRACED_KEYS: tuple[str, ...] = tuple(k for k, f in FIELDS.items() if f.traced)
STRUCTURAL_KEYS: tuple[str, ...] = tuple(k for k, f in FIELDS.items() if f.variant)
"""Structural keys that ``[sweep.variants]`` can sweep (each value compiles a new variant)."""

__all__ = ["FIELDS", "PARAMS_FIELDS", "REFERENCE_DEFAULTS", "REFERENCE_KEYS", "SEA_SECTIONS", "SECTIONS",
           "STRUCTURAL_KEYS",
           "TRACED_KEYS", "Field", "Source", "Spec", "controller_fields", "controller_section", "fields_for",
           "kind_defaults", "vessel_fields"]
