"""The runs filter language, run in SQL on SQLite and PostgreSQL, and its errors."""

from __future__ import annotations

from datetime import timedelta, timezone

import pytest

from storage import Store
from storage.run_filter import InvalidFilter, check, parse


@pytest.fixture
def lab(store: Store) -> dict[str, int]:
    """Four runs a researcher would filter: two methods, an α grid, a paper tag, latest rewards."""
    runs = {
        "c1": store.create_run("paper", config={"alpha": 0.001, "mpo": {"epsilon": 0.1}},
                               tags=["paper", "sweep:3"], task="cartpole-swingup",
                               method="constrained", seed=0),
        "c2": store.create_run("paper", config={"alpha": 1e-05, "note": "1e-3 is not a number"},
                               tags=["paper"], task="cartpole-swingup", method="constrained",
                               seed=1),
        "p1": store.create_run("grid", config={"alpha": 0.1, "mpo": {"epsilon": 0.1}},
                               tags=["sweep:3"], task="cheetah-velocity", method="penalty",
                               seed=0, notes="Overshoots at 2 m/s"),
        "p2": store.create_run("grid", config={"alpha": "high"}, task="cheetah-velocity",
                               method="penalty", seed=2),
    }  # fmt: skip
    ids = {k: r.id for k, r in runs.items()}
    store.write_batch(ids["c1"], {"eval/reward": {"step": [1, 2], "value": [0.2, 0.95]}})
    store.write_batch(ids["c2"], {"eval/reward": {"step": [1, 2], "value": [0.99, 0.5]}})
    store.write_batch(ids["p1"], {"eval/reward": {"step": [1], "value": [0.91]}})
    store.write_batch(ids["p2"], {"eval/reward": {"step": [1], "value": ["nan"]}})
    return ids


def names(store: Store, lab: dict[str, int], text: str) -> set[str]:
    by_id = {v: k for k, v in lab.items()}
    runs, count = store.list_runs(filter=text)
    assert count == len(runs)
    return {by_id[r.id] for r in runs}


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        # the example: every kind of field at once
        ("method = constrained and params.alpha < 0.01 and metrics.eval/reward > 0.9 and "
         "tags.paper", {"c1"}),
        ("params.alpha < 0.01", {"c1", "c2"}),  # numbers, not text: '1e-05' < '0.01'
        ("params.alpha = 1e-3", {"c1"}),  # a number matches however it was written
        ("params.alpha = high", {"p2"}),
        ("params.alpha >= 0.001 and params.alpha <= 0.1", {"c1", "p1"}),
        ("params.alpha != 0.1", {"c1", "c2", "p2"}),  # runs that have the param
        ("params.mpo.epsilon = 0.1", {"c1", "p1"}),
        ("params.note", {"c2"}),  # has the param
        ("params.note ~ NUMBER", {"c2"}),  # contains, any case
        ("metrics.eval/reward > 0.9", {"c1", "p1"}),  # the latest value, not the best
        ("metrics.eval/reward < 2", {"c1", "c2", "p1"}),  # a NaN latest compares false
        ("tags.paper", {"c1", "c2"}),
        ("tags.sweep:3 and not tags.paper", {"p1"}),
        ("tags.paper = false", {"p1", "p2"}),
        ("method = penalty or seed = 1", {"c2", "p1", "p2"}),
        ("method = penalty and (seed = 0 or seed = 2)", {"p1", "p2"}),
        ("method = penalty or method = constrained and seed = 1", {"c2", "p1", "p2"}),  # and first
        ("NOT method = penalty", {"c1", "c2"}),
        ("not notes ~ overshoots", {"c1", "c2", "p2"}),  # runs without notes too, as with !~
        ("experiment = grid", {"p1", "p2"}),
        ("task ~ cheetah", {"p1", "p2"}),
        ("notes ~ 'overshoots at'", {"p1"}),
        ("notes !~ overshoots", {"c1", "c2", "p2"}),  # runs without notes do not contain it
        ("id > 0 and created_at > 2000-01-01", {"c1", "c2", "p1", "p2"}),
        ("name = 'no such run'", set()),
    ],
)  # fmt: skip
def test_filter_selects_the_runs_a_user_means(
    store: Store, lab: dict[str, int], text: str, expected: set[str]
) -> None:
    assert names(store, lab, text) == expected


def test_filter_pages_and_counts_in_sql(store: Store, lab: dict[str, int]) -> None:
    page, count = store.list_runs(filter="task ~ cartpole or task ~ cheetah", limit=1,
                                  order_by="id")  # fmt: skip
    assert count == 4 and [r.id for r in page] == [lab["c1"]]
    page, count = store.list_runs(tag="sweep:3", limit=1, offset=1, order_by="id")
    assert count == 2 and [r.id for r in page] == [lab["p1"]]


def test_a_percent_or_underscore_in_a_contains_value_is_literal(store: Store) -> None:
    a = store.create_run(notes="lr_1 at 50%").id
    store.create_run(notes="lrX1 at 50 and more")
    assert [r.id for r in store.list_runs(filter="notes ~ 'lr_1 at 50%'")[0]] == [a]


def test_contains_ignores_the_case_of_every_letter_on_both_databases(store: Store) -> None:
    a = store.create_run(name="Überschwinger ÉTÉ", notes="Ωmega run").id
    store.create_run(name="uber plain", notes="omega")
    for text in ("name ~ über", "name ~ 'été'", "notes ~ ωMEGA", "name ~ ÜBER and notes ~ Ω"):
        assert [r.id for r in store.list_runs(filter=text)[0]] == [a], text
    assert a not in [r.id for r in store.list_runs(filter="name !~ überschwinger")[0]]


@pytest.mark.parametrize(
    ("text", "message", "column"),
    [
        ("method constrained", "expected an operator", 8),
        ("params.alpha < abc", "needs a number, not 'abc'", 16),
        ("seed >", "expected a value after '>'", 7),
        ("colour = red", "unknown field 'colour'", 1),
        ("(method = a", "expected ')'", 12),
        ("method = 'a", "unterminated quote", 10),
        ("name < x", "name is text", 6),
        ("metrics.eval/reward ~ 0.9", "is a number", 21),
        ("tags.paper > 1", "is there or not", 12),
        ("created_at > yesterday", "needs a date or time", 14),
        ("method = a seed = 1", "join conditions with 'and' or 'or'", 12),
        ("method = a and", "expected a field, found the end of the filter", 15),
        ("params. = 1", "needs a key", 1),
        ("method = a ; drop table runs", "unexpected character ';'", 12),
        ("id = 1e20", "below 2^63", 6),
    ],
)
def test_errors_point_at_the_offending_token(text: str, message: str, column: int) -> None:
    with pytest.raises(InvalidFilter) as e:
        check(text)
    assert message in str(e.value)
    assert e.value.column == column and str(e.value).endswith(f"at column {column}")


def test_deep_nesting_is_refused_not_a_recursion_error() -> None:
    with pytest.raises(InvalidFilter, match="nested deeper"):
        parse("(" * 500 + "seed = 1" + ")" * 500)
    with pytest.raises(InvalidFilter, match="longer than"):
        parse("seed = 1 or " * 400 + "seed = 2")


def test_quoted_keys_and_values(store: Store) -> None:
    a = store.create_run(config={"my key": "two words"}).id
    store.create_run(config={"my key": "1"})
    assert [r.id for r in store.list_runs(filter="params.\"my key\" = 'two words'")[0]] == [a]
    # a quoted number is text: '1' matches the text 1, as does the number 1
    assert len(store.list_runs(filter="params.\"my key\" = '1'")[0]) == 1


@pytest.mark.parametrize(
    ("order_by", "expected"),
    [
        ("metrics.eval/reward", ["c2", "p1", "c1", "p2"]),  # 0.5, 0.91, 0.95 by latest; NaN last
        ("-metrics.eval/reward", ["c1", "p1", "c2", "p2"]),  # missing values stay last
        ("params.alpha", ["c2", "c1", "p1", "p2"]),  # 1e-05 < 0.001 < 0.1 as numbers, text after
        ("-params.alpha", ["p1", "c1", "c2", "p2"]),
        ("params.note", ["c2", "c1", "p1", "p2"]),  # only c2 has it; ties by id
    ],
)
def test_runs_sort_in_sql_by_a_metric_or_a_param(
    store: Store, lab: dict[str, int], order_by: str, expected: list[str]
) -> None:
    by_id = {v: k for k, v in lab.items()}
    page, count = store.list_runs(order_by=order_by, limit=10)
    assert [by_id[r.id] for r in page] == expected and count == 4
    page, _ = store.list_runs(order_by=order_by, limit=2, offset=1)  # pages of the same order
    assert [by_id[r.id] for r in page] == expected[1:3]


def test_a_time_with_an_offset_compares_as_the_same_instant(store: Store) -> None:
    run = store.create_run()
    created = store.get_run(run.id).created_at  # UTC
    later = (created + timedelta(minutes=30)).astimezone(timezone(timedelta(hours=2)))
    assert [r.id for r in store.list_runs(filter=f"created_at < '{later.isoformat()}'")[0]] == [
        run.id
    ]  # 30 min after creation, written in UTC+2: still after it
    earlier = (created - timedelta(minutes=30)).astimezone(timezone(timedelta(hours=-5)))
    assert store.list_runs(filter=f"created_at < '{earlier.isoformat()}'")[0] == []
