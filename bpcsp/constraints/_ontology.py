"""The scene ontology: entity kinds, their models and relations, loaded from YAML.

An ontology file (``ontology/residential.yaml``)::

    name: residential
    entities:
      outlet:
        kind: object
        model: outlet_cover               # a bundled model name or a path
        relations:
          - on: wall
          - height_above: {of: floor, value: 12 in, tolerance: 1 in}
          - faces: camera

Relations: ``perpendicular_to: E``, ``stands_on: E``, ``on: E`` (lies in the plane of
and has the orientation of E), ``height_above: {of: E, value, tolerance}`` (units
allowed), ``faces: camera``, ``same_orientation_as: E``.  Loading validates the schema;
errors name the file, the entity and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from ..model import ObjectModel, resolve_bundled
from ..units import parse_length

__all__ = ["Relation", "EntityKind", "Ontology", "RELATIONS", "ontology_path", "load_ontology"]

#: Relation names and the type of their argument.
RELATIONS = {"perpendicular_to": "entity", "stands_on": "entity", "on": "entity",
             "height_above": "height", "faces": "camera", "same_orientation_as": "entity"}
KINDS = {"plane", "object", "strip", "opening"}
_ENTITY_KEYS = {"kind", "model", "description", "relations", "known", "sampling"}


@dataclass(frozen=True)
class Relation:
    """One relation of an entity: ``name`` to ``other``, with a value where it has one."""

    name: str
    other: str
    value: float | None = None
    tolerance: float | None = None

    def __str__(self) -> str:
        if self.name == "height_above":
            return (f"height_above({self.other}) = {self.value / 0.0254:.1f} in ± "
                    f"{self.tolerance / 0.0254:.1f} in")
        return f"{self.name}({self.other})"


@dataclass(frozen=True)
class EntityKind:
    name: str
    kind: str
    model_name: str | None = None
    description: str = ""
    relations: tuple = ()
    known: bool = False
    sampling: dict = field(default_factory=dict)
    source: str | None = None

    def relation(self, name: str) -> Relation | None:
        for r in self.relations:
            if r.name == name:
                return r
        return None

    def model(self) -> ObjectModel:
        if self.model_name is None:
            raise InputError(f"entity {self.name!r} has no model", source=self.source,
                             field=f"entities.{self.name}.model")
        path = Path(self.model_name)
        if self.source and not path.is_absolute() and path.suffix in (".yaml", ".yml"):
            path = Path(self.source).parent / path
            return ObjectModel.load(path)
        return ObjectModel.load(self.model_name)


def ontology_path(name_or_path) -> Path:
    """Resolve a bundled ontology name (``residential``) or a path to a YAML file."""
    return resolve_bundled("ontology", name_or_path)


class Ontology:
    """Entity kinds by name; ``Ontology.load("residential")`` or a path.

    Several files can be merged (``extend``): a user's own YAML can add an entity
    (a thermostat, a fire-alarm pull station) without touching the bundled one.
    """

    def __init__(self, name: str, entities: dict[str, EntityKind]):
        self.name = name
        self.entities = dict(entities)

    @classmethod
    def load(cls, *names_or_paths) -> "Ontology":
        from ..io import load_yaml

        if not names_or_paths:
            names_or_paths = ("residential",)
        onto = None
        for item in names_or_paths:
            path = ontology_path(item)
            data = load_yaml(path, "ontology")
            part = cls.from_dict(data, source=str(path), base=onto)
            onto = part if onto is None else onto.extend(part)
        onto._validate_references()
        return onto

    @classmethod
    def from_dict(cls, data: dict, *, source: str | None = None, base: "Ontology | None" = None
                  ) -> "Ontology":
        unknown = {str(k) for k in data} - {"name", "entities", "description"}
        if unknown:
            raise InputError(f"unknown key(s) {', '.join(sorted(unknown))}; expected name, "
                             "entities, description", source=source, field=sorted(unknown)[0])
        ents = data.get("entities")
        if not isinstance(ents, dict) or not ents:
            raise InputError("expected a mapping of entity names", source=source,
                             field="entities")
        out = {}
        for ename, spec in ents.items():
            where = f"entities.{ename}"
            if not isinstance(ename, str) or not ename:
                raise InputError("an entity name must be a non-empty string", source=source,
                                 field=where)
            if not isinstance(spec, dict):
                raise InputError("expected a mapping", source=source, field=where)
            bad = {str(k) for k in spec} - _ENTITY_KEYS
            if bad:
                raise InputError(f"unknown key(s) {', '.join(sorted(bad))}; expected one of "
                                 f"{', '.join(sorted(_ENTITY_KEYS))}", source=source,
                                 field=f"{where}.{sorted(bad)[0]}")
            kind = spec.get("kind", "object")
            if not isinstance(kind, str) or kind not in KINDS:
                raise InputError(f"unknown kind {kind!r}; expected one of "
                                 f"{', '.join(sorted(KINDS))}", source=source,
                                 field=f"{where}.kind")
            rels = []
            if not isinstance(spec.get("relations") or [], list):
                raise InputError("expected a list of relations", source=source,
                                 field=f"{where}.relations")
            for i, r in enumerate(spec.get("relations") or []):
                rw = f"{where}.relations[{i}]"
                if not isinstance(r, dict) or len(r) != 1:
                    raise InputError("expected one 'relation: argument' pair", source=source,
                                     field=rw)
                (rname, arg), = r.items()
                if rname is True:      # YAML 1.1 reads a bare `on:` key as boolean true
                    rname = "on"
                if rname not in RELATIONS:
                    raise InputError(f"unknown relation {rname!r}; expected one of "
                                     f"{', '.join(sorted(RELATIONS))}", source=source,
                                     field=rw)
                if RELATIONS[rname] == "height":
                    if not isinstance(arg, dict) or set(arg) - {"of", "value", "tolerance"} \
                            or "value" not in arg:
                        raise InputError("expected {of: <entity>, value: <length>, "
                                         "tolerance: <length>}", source=source,
                                         field=f"{rw}.height_above")
                    value = parse_length(arg["value"], source=source,
                                         field=f"{rw}.height_above.value")
                    tol = parse_length(arg.get("tolerance", "0 m"), source=source,
                                       field=f"{rw}.height_above.tolerance")
                    if tol < 0:
                        raise InputError("tolerance must not be negative", source=source,
                                         field=f"{rw}.height_above.tolerance")
                    rels.append(Relation(rname, str(arg.get("of", "floor")), value, tol))
                elif RELATIONS[rname] == "camera":
                    if arg != "camera":
                        raise InputError(f"expected 'camera', got {arg!r}", source=source,
                                         field=f"{rw}.{rname}")
                    rels.append(Relation(rname, "camera"))
                else:
                    if not isinstance(arg, str):
                        raise InputError(f"expected an entity name, got {arg!r}",
                                         source=source, field=f"{rw}.{rname}")
                    rels.append(Relation(rname, arg))
            model = spec.get("model")
            if model is not None and (not isinstance(model, str) or not model):
                raise InputError(f"expected a model name or path, got {model!r:.40}",
                                 source=source, field=f"{where}.model")
            if not isinstance(spec.get("sampling") or {}, dict):
                raise InputError("expected a mapping", source=source, field=f"{where}.sampling")
            if kind == "object" and model is None:
                raise InputError("an object needs a model", source=source,
                                 field=f"{where}.model")
            out[ename] = EntityKind(ename, kind, model, str(spec.get("description", "")).strip(),
                                    tuple(rels), bool(spec.get("known", False)),
                                    dict(spec.get("sampling") or {}), source)
        return cls(str(data.get("name", Path(source).stem if source else "ontology")), out)

    def extend(self, other: "Ontology") -> "Ontology":
        merged = dict(self.entities)
        merged.update(other.entities)
        return Ontology(f"{self.name}+{other.name}", merged)

    def _validate_references(self) -> None:
        for e in self.entities.values():
            for r in e.relations:
                if r.other != "camera" and r.other not in self.entities:
                    raise InputError(f"relation {r.name} refers to unknown entity {r.other!r}; "
                                     f"entities: {', '.join(sorted(self.entities))}",
                                     source=e.source, field=f"entities.{e.name}.relations")
                if r.name == "height_above":
                    of = self.entities[r.other]
                    if not (of.kind == "plane" and of.known):
                        raise InputError(f"height_above is measured from a known plane (the "
                                         f"floor); {r.other!r} is not one (kind: "
                                         f"{of.kind})", source=e.source,
                                         field=f"entities.{e.name}.relations")
        self._check_cycles()
        for e in self.entities.values():
            if e.model_name is not None:
                e.model()  # validates the model file now, naming it

    def _check_cycles(self) -> None:
        """Relations between entities must not form a cycle (a above b above a)."""
        state: dict[str, int] = {}            # 1 on the path, 2 done
        for start in self.entities:
            if start in state:
                continue
            path = [start]
            stack = [iter([r for r in self.entities[start].relations if r.other != "camera"])]
            state[start] = 1
            while stack:
                r = next(stack[-1], None)
                if r is None:
                    state[path.pop()] = 2
                    stack.pop()
                    continue
                if state.get(r.other) == 1:
                    cyc = path[path.index(r.other):] + [r.other]
                    e = self.entities[path[-1]]
                    raise InputError(f"relations form a cycle: {' -> '.join(cyc)}",
                                     source=e.source, field=f"entities.{e.name}.relations")
                if r.other not in state:
                    state[r.other] = 1
                    path.append(r.other)
                    stack.append(iter([q for q in self.entities[r.other].relations
                                       if q.other != "camera"]))

    def __getitem__(self, name: str) -> EntityKind:
        if name not in self.entities:
            raise InputError(f"unknown entity {name!r}; entities: "
                             f"{', '.join(sorted(self.entities))}", field="target")
        return self.entities[name]

    def __contains__(self, name) -> bool:
        return name in self.entities

    def targets(self) -> list[str]:
        """Entities that have a model (what sense() can look for)."""
        return sorted(n for n, e in self.entities.items() if e.model_name)


_ONTOLOGY_CACHE: dict = {}


def load_ontology(*names):
    """The merged ontology of ``names`` (bundled names or paths), cached per process."""
    key = tuple(str(n) for n in names) or ("residential",)
    if key not in _ONTOLOGY_CACHE:
        _ONTOLOGY_CACHE[key] = Ontology.load(*key)
    return _ONTOLOGY_CACHE[key]
