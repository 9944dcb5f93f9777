"""Fuzzing the language's front door: seeded mutants of the shipped skills (deleted keys, swapped
types, extreme and scaled numbers, aliases and merges, unicode and duplicate ids, cycles in
``then``, deep nesting) go through the reader, the schema and the compiler in process. Each is
either valid or refused with positioned, worded problems; none raises anything but the
language's own error, and none hangs. Some valid mutants then run for a second of simulated
time on the MuJoCo Panda: they compile into something the runner can execute."""

from __future__ import annotations

import copy
import dataclasses
import random
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from types import FrameType
from typing import Any

import pytest
import yaml

from tactile_dsl.compiled import CompiledSkill
from tactile_dsl.errors import SkillFileError, TskillError
from tactile_dsl.language.compiler import CheckResult, check_document
from tactile_dsl.language.source import parse_source_text
from tactile_dsl.run.api import simulation_backend
from tactile_dsl.run.options import RunOptions
from tactile_dsl.run.skill import run_on_backend
from tactile_dsl.sim.scenes import build_scene

from ..conftest import SKILLS

N_MUTANTS = 320
N_RUNS = 24  # valid mutants run for RUN_SECONDS of simulated time
RUN_SECONDS = 1.0
HANG_GUARD_S = 600  # a generous bound against a hang (not a timing figure)

EXTREMES: list[Any] = [
    1e308,
    -1e308,
    1e-308,
    0,
    -0.0,
    1e7,
    3.4e38,
    2**63,
    -1,
    -5,
    10**400,
    float("inf"),
    float("nan"),
]
OTHER_TYPES: list[Any] = [
    "text",
    "$nowhere",
    "-$press_force",
    [],
    {},
    None,
    True,
    [1, 2, 3],
    {"a": 1},
]
IDS: list[str] = ["ëngage", "引き", "😀", "a" * 65, "", "A", "x y", "next", "fail", "_"]


Path = tuple[Any, ...]


def _paths(node: Any, path: Path = ()) -> Iterator[Path]:
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*path, i))


def _get(data: Any, path: Path) -> Any:
    for p in path:
        data = data[p]
    return data


def _set(data: Any, path: Path, value: Any) -> None:
    _get(data, path[:-1])[path[-1]] = value


def _numbers(data: Any) -> list[Path]:
    return [
        p
        for p in _paths(data)
        if p and isinstance(_get(data, p), int | float) and not isinstance(_get(data, p), bool)
    ]


def _delete_key(rng: random.Random, data: Any) -> None:
    maps = [p for p in _paths(data) if isinstance(_get(data, p), dict) and _get(data, p)]
    node = _get(data, rng.choice(maps))
    del node[rng.choice(list(node))]


def _swap_type(rng: random.Random, data: Any) -> None:
    _set(data, rng.choice([p for p in _paths(data) if p]), copy.deepcopy(rng.choice(OTHER_TYPES)))


def _extreme_number(rng: random.Random, data: Any) -> None:
    _set(data, rng.choice(_numbers(data)), rng.choice(EXTREMES))


def _scaled_number(rng: random.Random, data: Any) -> None:
    path = rng.choice(_numbers(data))
    value = _get(data, path)
    scaled = value * rng.uniform(0.7, 1.4)
    _set(data, path, int(scaled) if isinstance(value, int) else scaled)


def _primitives(data: Any) -> list[dict[str, Any]]:
    prims = data.get("primitives") if isinstance(data, dict) else None
    return [p for p in prims if isinstance(p, dict)] if isinstance(prims, list) else []


def _unicode_id(rng: random.Random, data: Any) -> None:
    prims = _primitives(data)
    if prims:
        rng.choice(prims)["id"] = rng.choice(IDS)


def _duplicate_id(rng: random.Random, data: Any) -> None:
    prims = _primitives(data)
    if len(prims) > 1:
        a, b = rng.sample(prims, 2)
        a["id"] = b.get("id")


def _cycle_then(rng: random.Random, data: Any) -> None:
    prims = _primitives(data)
    ids = [p.get("id") for p in prims] + ["next", "fail", "nowhere"]
    with_transitions = [p for p in prims if isinstance(p.get("transitions"), list)]
    if not with_transitions:
        if prims:
            rng.choice(prims)["transitions"] = [{"when": "completed", "then": rng.choice(ids)}]
        return
    ts = [t for t in rng.choice(with_transitions)["transitions"] if isinstance(t, dict)]
    if ts:
        rng.choice(ts)["then"] = rng.choice(ids)


def _alias(rng: random.Random, data: Any) -> None:
    """Share one node in two places: the dump writes an anchor and an alias."""
    maps = [p for p in _paths(data) if p and isinstance(_get(data, p), dict | list)]
    a, b = rng.choice(maps), rng.choice(maps)
    if a[: len(b)] != b and b[: len(a)] != a:  # neither inside the other
        _set(data, a, _get(data, b))


def _deep(rng: random.Random, data: Any) -> None:
    node: Any = 1.0
    for _ in range(rng.choice([10, 70, 200])):
        node = [node]
    _set(data, rng.choice([p for p in _paths(data) if p]), node)


MUTATIONS: list[Callable[[random.Random, Any], None]] = [
    _delete_key,
    _swap_type,
    _extreme_number,
    _scaled_number,
    _scaled_number,
    _scaled_number,
    _unicode_id,
    _duplicate_id,
    _cycle_then,
    _alias,
    _deep,
]


def _dump(rng: random.Random, data: Any) -> str:
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=rng.random() < 0.5)
    if rng.random() < 0.15 and "&id001" in text:
        # a merge of the anchored node into a mapping (YAML's '<<'), as a hand-written file has
        text = text.replace("\nlimits:\n", "\nlimits:\n  <<: *id001\n", 1)
    return text


def mutants(n: int, seed: int = 12) -> Iterator[tuple[str, str]]:
    """``n`` (name, text) mutants, one to three mutations each, from the shipped skills."""
    rng = random.Random(seed)
    bases = [(p.stem, yaml.safe_load(p.read_text(encoding="utf-8"))) for p in SKILLS]
    for i in range(n):
        name, base = rng.choice(bases)
        data = copy.deepcopy(base)
        ops = [rng.choice(MUTATIONS) for _ in range(rng.choice([1, 1, 2, 3]))]
        for op in ops:
            # the node a mutation wants may be gone (an earlier mutation took it)
            with suppress(KeyError, IndexError, TypeError, AttributeError, ValueError):
                op(rng, data)
        try:
            text = _dump(rng, data)
        except (yaml.YAMLError, RecursionError, OverflowError):
            continue
        yield f"{i}:{name}:{'+'.join(op.__name__.strip('_') for op in ops)}", text


@contextmanager
def hang_guard(seconds: int) -> Iterator[None]:
    def stop(signum: int, frame: FrameType | None) -> None:
        raise TimeoutError(f"no answer within {seconds} s: a hang")

    old = signal.signal(signal.SIGALRM, stop)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def check(text: str) -> CheckResult:
    """The language's verdict on ``text``: parse errors come as a result without a policy."""
    try:
        doc = parse_source_text(text, "t.yaml")
    except SkillFileError as exc:
        return CheckResult("t.yaml", None, exc.problems)
    return check_document(doc)


def _assert_worded(name: str, result: CheckResult) -> None:
    assert result.ok or result.errors, name  # refused means at least one error
    for p in result.problems:
        text = p.format()
        assert p.path == "t.yaml" and p.line >= 1 and p.column >= 1, (name, text)
        assert p.message.strip(), (name, text)
        for internal in ("Traceback", "errors.pydantic.dev", "object at 0x", "<class", "Error("):
            assert internal not in text, (name, text)


@pytest.fixture(scope="module")
def verdicts() -> list[tuple[str, CheckResult]]:
    out: list[tuple[str, CheckResult]] = []
    with hang_guard(HANG_GUARD_S):
        for name, text in mutants(N_MUTANTS):
            out.append((name, check(text)))
    return out


def test_every_mutant_is_valid_or_refused_in_words_at_a_position(
    verdicts: list[tuple[str, CheckResult]],
) -> None:
    assert len(verdicts) >= 300
    for name, result in verdicts:
        _assert_worded(name, result)
    valid = sum(r.ok for _, r in verdicts)
    # the mutator keeps enough skills valid to reach the compiler's later stages, and breaks
    # enough to exercise the errors
    assert 0.1 * len(verdicts) < valid < 0.9 * len(verdicts), valid


def test_the_mutations_reach_every_stage(verdicts: list[tuple[str, CheckResult]]) -> None:
    messages = [p.message for _, r in verdicts for p in r.problems]
    for expected in (
        "must lie in",  # the bounds
        "unknown field",  # the schema
        "missing required field",
        "duplicate",  # ids
        "expected",  # types
    ):
        assert any(expected in m for m in messages), expected


def _short(skill: CompiledSkill) -> CompiledSkill:
    return dataclasses.replace(skill, limits=dataclasses.replace(skill.limits, timeout=RUN_SECONDS))


def test_valid_mutants_run_for_a_second_on_the_simulated_panda(
    verdicts: list[tuple[str, CheckResult]],
) -> None:
    runnable = [(n, r.policy) for n, r in verdicts if r.policy is not None and "scaled" in n]
    assert len(runnable) >= N_RUNS
    ran = 0
    for name, policy in runnable[:N_RUNS]:
        assert policy is not None and policy.scene is not None
        try:
            scene = build_scene(policy.scene, policy.tool, dict(policy.scene_settings), None)
        except TskillError:
            continue  # a scene setting its scene refuses: the user's error, worded
        result = run_on_backend("t.yaml", _short(policy), simulation_backend(scene), RunOptions())
        s = result.summary
        assert 0.0 < s.sim_time_s <= RUN_SECONDS + 0.01, name
        assert s.reason, name
        ran += 1
    assert ran >= N_RUNS - 4
