"""Cards: the JSON record beside every artifact autophoto ships, as typed models.

Every shipped artifact ``NAME.pt`` or ``NAME.gz`` has a card ``NAME.json``: the command that made
it, its configuration, seed, data, metrics, the package versions and the artifact's SHA-256.
:class:`Card` is its schema (a pydantic model); :class:`AgentCard`, :class:`ImitationCard`,
:class:`AestheticCard` and :class:`ResultsCard` add the fields of one kind of artifact.

    card = read_card("autophoto/weights/agent-cpu.pt")     # the card beside it, typed
    card.metrics["table2"], card.steps
    record_metrics(card_path(path), {"table2": ...})        # what `autophoto evaluate --record-cards` does
    ship("agent", write, dest, card)                        # an artifact and its card, checksummed

One reader (:func:`read_card`) and one writer (:func:`write_card`). A card of an earlier form is
read by migrating it to the current schema (:data:`SCHEMA`, see :func:`migrate`), so the rest of
the package sees one form only; a card that does not fit is refused in one line naming the file,
the field and the fix. :func:`ship` is how every artifact kind is written: the file and its card,
each atomically, and never over a file autophoto did not ship. :func:`verify_artifact` checks an
artifact against the checksum of its card before it is loaded.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
    model_validator,
)

from ._io import atomic_write, gzip_text, load_card, read_json_gz, sha256_file
from .errors import ArtifactError, InputError, InputTypeError, MissingFileError, OutputExistsError
from .paths import WEIGHTS_DIR

#: the schema every card is written in; an earlier card is migrated when read (:func:`migrate`)
#: 1: no ``schema`` field; ``kind`` only on aesthetic models (``"aesthetic-model"``); ``world``
#:    named the world a card was made in (2: ``made_in_world``)
#: 2: ``schema`` and ``kind`` on every card
SCHEMA = 2

#: the folder of the artifacts shipped inside the package (autophoto/weights)
SHIPPED_DIR = WEIGHTS_DIR

Number = StrictInt | StrictFloat  # an int stays an int, a float a float (strict: never a bool or a string)
Sha256 = Annotated[StrictStr, Field(pattern=r"^[0-9a-f]{64}$")]
RESULTS_KINDS = ("table2", "table3", "loss-ablation")


# ------------------------------------------------------------------------------ the models
class Card(BaseModel):
    """The fields every card may hold (every one optional: a run's card holds what its run knew).
    Fields a later version adds are kept as they are (and written back)."""

    model_config = ConfigDict(extra="allow", strict=True, populate_by_name=True)

    schema_version: StrictInt = Field(SCHEMA, alias="schema")
    kind: StrictStr | None = None
    artifact: StrictStr | None = None
    what: StrictStr | None = None
    command: StrictStr | None = None
    config: dict[StrictStr, Any] = {}
    seed: StrictInt | dict[StrictStr, StrictInt | None] | None = None  # a grid: {"train", "spread", "eval"}
    data: dict[StrictStr, Any] | None = None
    metrics: dict[StrictStr, Any] = {}
    versions: dict[StrictStr, StrictStr | None] = {}
    choices_made_on: StrictStr | None = None
    notes: StrictStr | None = None
    made_in_world: StrictInt | None = None
    history: StrictStr | None = None
    sha256: Sha256 | None = None

    _order: tuple = PrivateAttr(default=())

    @model_validator(mode="wrap")
    @classmethod
    def _keep_the_order(cls, data, handler):
        card = handler(data)
        if isinstance(data, Mapping):
            card._order = tuple(data)  # noqa: SLF001 - its own attribute, set while it is built
        return card

    def to_json(self) -> dict:
        """The card as the JSON object :func:`write_card` writes: ``schema`` and ``kind`` first,
        then the fields in the order it was made with (only those it holds)."""
        d = self.model_dump(by_alias=True, exclude_unset=True, mode="json")
        d.pop("schema", None)
        d.pop("kind", None)
        order = {k: i for i, k in enumerate(self._order)}
        rest = sorted(d, key=lambda k: order.get(k, len(order)))
        return {"schema": self.schema_version, "kind": self.kind, **{k: d[k] for k in rest}}

    def replace(self, **changes) -> Card:
        """A copy with ``changes`` (field names as the card writes them), checked again."""
        return card_from_json({**self.to_json(), **changes}, f"the card of {self.artifact or 'an artifact'}")


class AgentCard(Card):
    """An agent's card (:func:`autophoto.agents.ppo.ship`): its policy, the steps and wall time it
    trained for, its learning curve and the aesthetic model whose features it sees."""

    kind: Literal["agent"] = "agent"
    format: StrictStr | None = None
    policy: dict[StrictStr, Any] | None = None
    steps: StrictInt | None = None
    wall_minutes: Number | None = None
    aesthetic_model: StrictStr | None = None
    aesthetic_hash: StrictStr | None = None
    learning_curve: list[dict[StrictStr, Any]] = []
    init_from: dict[StrictStr, Any] | None = None


class ImitationCard(Card):
    """An imitation policy's card (:func:`autophoto.agents.imitation.imitation_recipe`)."""

    kind: Literal["imitation"] = "imitation"
    method: StrictStr | None = None
    epochs: StrictInt | None = None
    training_s: Number | None = None


class AestheticCard(Card):
    """An aesthetic model's card (:func:`autophoto.aesthetics.train.train`, then
    :func:`autophoto.aesthetics.recipe.ship` adds Table I)."""

    kind: Literal["aesthetic"] = "aesthetic"
    mode: StrictStr | None = None
    iterations: StrictInt | None = None
    init: dict[StrictStr, Any] | None = None
    train_wall_s: Number | None = None
    device: StrictStr | None = None
    final_loss: dict[StrictStr, Any] | None = None
    learning_curve: list[dict[StrictStr, Any]] = []
    data_sets: dict[StrictStr, Any] | None = None
    recipe_data: dict[StrictStr, Any] | None = None
    table1: dict[StrictStr, Any] | None = None
    table1_markdown: StrictStr | None = None
    table1_by_split: dict[StrictStr, Any] | None = None
    heldout: dict[StrictStr, Any] | None = None


class ResultsCard(Card):
    """The card of a shipped results table (Table II, Table III, the loss ablation): gzipped JSON."""

    kind: Literal["table2", "table3", "loss-ablation"]


#: kind -> its card's model, and the suffix its artifact's name ends in
KINDS: dict[str, type[Card]] = {"agent": AgentCard, "imitation": ImitationCard, "aesthetic": AestheticCard,
                                **dict.fromkeys(RESULTS_KINDS, ResultsCard)}
SUFFIXES = {"agent": ".pt", "imitation": ".pt", "aesthetic": ".pt", **dict.fromkeys(RESULTS_KINDS, ".gz")}


# ------------------------------------------------------------------------------ migration
_WORLD_SUFFIX = re.compile(r"-w\d+$")


def _kind_of(card: Mapping) -> str | None:
    """The kind of a card of schema 1, told from what it holds; None when nothing tells."""
    kind = card.get("kind")
    if kind == "aesthetic-model":
        return "aesthetic"
    if isinstance(kind, str):
        return kind
    if str(card.get("format", "")).startswith("autophoto-agent"):
        return "agent"
    if "imitation" in str(card.get("method", "")):
        return "imitation"
    name = str(card.get("artifact") or "")
    if name.endswith(".gz"):
        stem = _WORLD_SUFFIX.sub("", name[:-3])
        return stem if stem in RESULTS_KINDS else None
    return None


def migrate(card: Mapping, name: str = "card") -> dict:
    """``card`` (a JSON object) in the current schema (:data:`SCHEMA`): a card of schema 1 gets
    its ``schema`` and ``kind`` (told from its fields) and ``made_in_world`` for ``world``. A card
    of a later schema is refused (this version cannot know what changed)."""
    card = dict(card)
    schema = card.get("schema", 1)
    if type(schema) is not int or schema < 1:
        raise InputError(f"{name}: its 'schema' must be a positive integer, got {schema!r}; restore the card "
                         "(git checkout, or ship its artifact again)")
    if schema > SCHEMA:
        raise InputError(f"{name} is a card of schema {schema}, written by a later autophoto (this one reads "
                         f"schemas up to {SCHEMA}); upgrade autophoto to read it")
    if schema == 1:
        world = card.pop("world", None)
        if world is not None and "made_in_world" not in card:
            card["made_in_world"] = world
        card = {"schema": SCHEMA, "kind": _kind_of(card), **{k: v for k, v in card.items() if k != "kind"}}
    return card


# ------------------------------------------------------------------------------ errors
_SAYS = {"dict_type": "must be an object (name -> value)", "list_type": "must be a list",
         "int_type": "must be an integer", "float_type": "must be a number", "string_type": "must be a string",
         "bool_type": "must be true or false", "literal_error": "must be", "string_pattern_mismatch":
         "must be 64 hexadecimal digits"}


def _describe(e: ValidationError, name: str) -> str:
    """One line naming the card, the first field that does not fit and the fix."""
    err = e.errors(include_url=False)[0]
    loc = [p for p in err["loc"] if not (isinstance(p, str) and ("[" in p or p in ("int", "float")))]
    field = ".".join(str(p) for p in loc) or "the card"
    got = err.get("input")
    got = f"a {type(got).__name__}" if isinstance(got, (dict, list)) else repr(got)[:60]
    says = _SAYS.get(err["type"], str(err["msg"]).removeprefix("Value error, "))
    if err["type"] == "literal_error":
        says = f"must be {err.get('ctx', {}).get('expected', 'another value')}"
    more = len(e.errors()) - 1
    return (f"{name}: its {field!r} {says}, got {got}{f' (and {more} more problems)' if more > 0 else ''}; fix "
            "or delete that entry, restore the card (git checkout) or ship its artifact again")


def card_from_json(obj, name: str = "card") -> Card:
    """The typed card of JSON object ``obj`` (migrated, see :func:`migrate`), its model chosen by
    its ``kind`` (:data:`KINDS`; a kind this version does not know reads as a plain :class:`Card`).
    ``name``: the file, for the messages."""
    if not isinstance(obj, Mapping):
        raise InputError(f"{name}: a card must be a JSON object, got {type(obj).__name__}; restore the card "
                         "(git checkout) or ship its artifact again")
    obj = migrate(obj, name)
    try:
        return KINDS.get(obj.get("kind"), Card).model_validate(obj)
    except ValidationError as e:
        raise InputError(_describe(e, name)) from None


# ------------------------------------------------------------------------------ reading and writing
def card_path(path) -> Path:
    """The JSON card beside an artifact (``agent-cpu.pt`` -> ``agent-cpu.json``; a card is its own)."""
    return Path(path).with_suffix(".json")


def read_card(path, required: bool = True) -> Card | None:
    """The card of artifact ``path`` (or the card file itself, see :func:`card_path`), typed and in
    the current schema. A missing card raises :class:`MissingFileError` (None when not
    ``required``); a card that is not JSON, or does not fit its model, :class:`InputError`, both
    naming the file."""
    card = card_path(path)
    if not card.exists():
        if not required:
            return None
        raise MissingFileError(f"{card}: no card there (the JSON record beside {card.stem}.pt or .gz); "
                               "restore it (git checkout) or ship its artifact again")
    return card_from_json(load_card(card), str(card))


def write_card(path, card: Card | Mapping) -> Path:
    """Write ``card`` (a :class:`Card`, or a JSON object checked into one) as the card of artifact
    ``path`` (see :func:`card_path`), atomically; returns the card's path."""
    target = card_path(path)
    if not isinstance(card, Card):
        card = card_from_json(card, f"the card for {target}")
    text = json.dumps(card.to_json(), indent=1, allow_nan=True) + "\n"
    return atomic_write(target, lambda f: f.write(text.encode("utf-8")))


def plain_json(obj, what: str = "card", allow_nan: bool = True):
    """``obj`` as plain JSON values (tuples become lists, a str subclass a str), what a torch file
    loaded with ``weights_only=True`` can hold; :class:`InputTypeError` naming ``what`` when a value
    is not JSON."""
    try:
        return json.loads(json.dumps(obj, allow_nan=allow_nan))
    except (TypeError, ValueError) as e:
        raise InputTypeError(f"the {what} must hold only JSON values (None/bool/int/float/str/list/dict): {e}") from e


def record_metrics(card, metrics: Mapping) -> Card:
    """Merge ``metrics`` (``{'table2': ...}``, ``{'preference_study': ...}``) into the card at
    ``card`` (the card file, or its artifact), atomically; returns the card written."""
    new = read_card(card)
    new = new.replace(metrics={**new.metrics, **plain_json(dict(metrics), "metrics")})
    write_card(card, new)
    return new


# ------------------------------------------------------------------------------ checking an artifact
def is_shipped(path) -> bool:
    """Whether ``path`` is one of the package's shipped artifacts (a file in :data:`SHIPPED_DIR`)."""
    return Path(path).resolve().parent == SHIPPED_DIR


def verify_artifact(path, required: bool | None = None) -> Card | None:
    """Check ``path`` against the ``sha256`` of its card and return the card (None: no card). An
    artifact without a card, or whose card records no checksum, passes unless ``required``
    (default: when it is shipped, see :func:`is_shipped`; their cards always hold one). A mismatch
    raises :class:`ArtifactError` naming the file and the command that regenerates it."""
    path = Path(path)
    required = is_shipped(path) if required is None else required
    card = read_card(path, required=False)
    if card is None or card.sha256 is None:
        if required:
            raise ArtifactError(f"{path}: its card {card_path(path)} records no sha256, so the file cannot be "
                                "verified; restore both from git or regenerate them")
        return card
    got = sha256_file(path)
    if got != card.sha256:
        how = card.command or "the recipe that made it"
        raise ArtifactError(
            f"{path} does not match its card {card_path(path).name}: SHA-256 {got[:16]}... instead of "
            f"{card.sha256[:16]}... (corrupt, truncated or edited). Regenerate it with `{how}` (then ship it "
            f"again), or restore the shipped file with `git checkout -- {path}`")
    return card


def load_shipped_results(path, kind: str | None = None):
    """The results of a shipped results file ``path`` (``NAME.gz``, see :func:`ship`), checked
    against its card's SHA-256 first; None where the file is not there. ``kind``: the ``kind``
    field the results must hold (a different file is refused, naming what it is)."""
    path = Path(path)
    if not path.is_file():
        return None
    verify_artifact(path, required=True)
    res = read_json_gz(path)
    if kind is not None and (not isinstance(res, dict) or res.get("kind") != kind):
        got = res.get("kind") if isinstance(res, dict) else type(res).__name__
        raise InputError(f"{path} holds {got!r} results, not {kind!r}")
    return res


def load_results_file(path=None, shipped=None):
    """``(results, path)``: those of shipped file ``shipped`` (checked against its card first)
    when ``path`` is None, else those at ``path`` (gzipped when it ends in ``.gz``, else JSON);
    ``(None, path)`` where the file is not there."""
    from ._io import read_json

    if path is None:
        return load_shipped_results(shipped), Path(shipped)
    path = Path(path)
    if not path.is_file():
        return None, path
    return (read_json_gz(path) if path.suffix == ".gz" else read_json(path, "results file")), path


# ------------------------------------------------------------------------------ shipping
def _check_ours(kind: str, dest: Path) -> None:
    """Refuse a ``dest`` (or its card) that autophoto did not ship, or that holds another kind."""
    card = card_path(dest)
    if dest.is_dir():
        raise OutputExistsError(f"{dest} is a folder; ship the artifact into a file path")
    if not dest.exists() and not card.exists():
        return
    try:
        old = read_card(card)
    except (InputError, MissingFileError) as e:
        why = "has no card beside it" if not card.exists() else f"has a card that is not autophoto's ({e})"
        raise OutputExistsError(f"{dest} exists and {why}: it is not an artifact autophoto shipped, so it is "
                                "not replaced; move it away or ship to another path") from None
    if old.kind is None or not old.versions.get("autophoto"):
        raise OutputExistsError(f"{card} is not a card autophoto wrote (no kind, or no autophoto version), so "
                                f"{dest} is not replaced; move both away or ship to another path")
    if old.kind != kind:
        raise OutputExistsError(f"{dest} is a shipped {old.kind}, not a {kind}, so it is not replaced; ship to "
                                "another path")


def ship(kind: str, src, dest, card: Card | Mapping | None = None) -> Path:
    """Ship an artifact of ``kind`` (:data:`KINDS`) to ``dest`` with its card; returns ``dest``.

    ``src``: a file (copied), ``bytes`` (written), or ``write(f, card)``, a function that writes
    the artifact into binary file ``f`` (``card``: the card as a JSON object, without the checksum,
    for an artifact that holds a copy of its card). ``card``: what the card records (command,
    config, seed, data, metrics ...); its ``schema``, ``kind``, ``artifact`` (``dest``'s name),
    ``versions`` (when missing) and ``sha256`` (of the file written) are set here.

    The artifact is written to a temporary file beside ``dest``, the card from its checksum, then
    the file is renamed over ``dest``: a reader finds the old artifact or the new one, and a run
    killed in between leaves a card that names the new file (the artifact is refused until it is
    shipped again). A ``dest`` that is not autophoto's (no card beside it, a foreign card, another
    kind's) is refused (:class:`OutputExistsError`), nothing written."""
    from .versions import versions

    if kind not in KINDS:
        raise InputError(f"unknown artifact kind {kind!r}; known: {', '.join(KINDS)}")
    dest = Path(dest)
    if dest.suffix != SUFFIXES[kind]:
        raise InputError(f"{dest}: a shipped {kind} ends in {SUFFIXES[kind]} (its card is {dest.stem}.json)")
    if isinstance(src, (str, os.PathLike)):
        src = Path(src)
        if not src.is_file():
            raise MissingFileError(f"{src}: no such file to ship")
        if src.resolve() == dest.resolve():
            raise InputError(f"{src} is already at {dest}: ship it into another path")
    elif not isinstance(src, bytes) and not callable(src):
        raise InputTypeError(f"src must be a file path, bytes or a function write(f, card), got {type(src).__name__}")
    _check_ours(kind, dest)
    if isinstance(card, Card):
        card = card.to_json()
    body = {k: v for k, v in migrate(plain_json(dict(card or {}), f"card of {dest}"), str(dest)).items()
            if k not in ("schema", "kind", "artifact", "sha256")}
    body = {"schema": SCHEMA, "kind": kind, "artifact": dest.name, **body}
    body.setdefault("versions", versions())
    embedded = card_from_json(body, f"the card of {dest}").to_json()  # checked before anything is written

    def write(f):
        if isinstance(src, Path):
            with open(src, "rb") as s:
                shutil.copyfileobj(s, f)
        elif isinstance(src, bytes):
            f.write(src)
        else:
            src(f, dict(embedded))

    def card_first(tmp: Path) -> None:
        write_card(dest, {**embedded, "sha256": sha256_file(tmp)})

    atomic_write(dest, write, before_replace=card_first)
    return dest


def ship_results(text: str, dest, card: Card | Mapping, kind: str) -> Path:
    """Ship results JSON ``text`` gzipped (reproducible bytes) to ``dest`` (``NAME.gz``) as
    ``kind`` (``'table2'``, ``'table3'``, ``'loss-ablation'``) with its card: :func:`ship`.
    :func:`load_shipped_results` reads it back, verified."""
    return ship(kind, gzip_text(text), dest, card)


__all__ = ["SCHEMA", "SHIPPED_DIR", "KINDS", "SUFFIXES", "RESULTS_KINDS", "Card", "AgentCard", "ImitationCard",
           "AestheticCard", "ResultsCard", "migrate", "card_from_json", "card_path", "read_card", "write_card",
           "plain_json", "record_metrics", "is_shipped", "verify_artifact", "load_shipped_results",
           "load_results_file", "ship", "ship_results"]
