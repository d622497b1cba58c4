"""The result store on its own: writes behind the response, found at once, kept on close;
a walk's samples kept once, and results stored in the older layout still read."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from server.api.convert import Output, WalkContext
from server.state.results import (
    WALK_ARRAYS,
    ResultStore,
    StoreClosedError,
    new_id,
    stored_walk,
    walk_arrays,
)
from tests.server.stores import SLOPE, open_store, three_step_walk


@pytest.fixture(scope="module")
def walk() -> Output:
    return three_step_walk()


def reopen(store: ResultStore) -> ResultStore:
    store.close()
    store.engine.dispose()
    return open_store(store.directory.parent, store.max_bytes)


def test_results_put_behind_are_all_kept_by_close(tmp_path, walk):
    store = open_store(tmp_path)
    ids = [new_id() for _ in range(40)]
    with store._lock:  # the writer cannot commit: everything is still queued at close()
        for rid in ids:
            assert store.put_behind(rid, walk)
        closing = threading.Thread(target=store.close)
        closing.start()
    closing.join()
    store = reopen(store)
    try:
        assert len(store) == len(ids)
        for rid in ids:
            got = store.get(rid)
            assert got is not None and got.json == walk.json  # byte for byte
            np.testing.assert_array_equal(got.table, walk.table)  # exact: stored as is
    finally:
        store.close()


def test_a_queued_result_is_found_at_once(tmp_path, walk):
    store = open_store(tmp_path)
    rid = new_id()
    found: list[object] = []
    with store._lock:  # hold the writer's commit: the row is not in the database yet
        assert store.put_behind(rid, walk)
        reader = threading.Thread(target=lambda: found.append(store.row(rid)))
        reader.start()
        reader.join(0.2)
        # Before the reader waited for the queue it answered None (a 404) here.
        assert found == []
    reader.join()
    try:
        assert found[0] is not None and found[0]["kind"] == "simulation"
        assert store.json_path(rid).read_bytes() == walk.json
    finally:
        store.close()


def test_a_result_put_after_close_is_refused(tmp_path, walk):
    store = open_store(tmp_path)
    store.close()
    with pytest.raises(StoreClosedError, match="closed"):
        store.put_behind(new_id(), walk)


def test_a_result_too_large_for_the_budget_is_not_queued(tmp_path, walk):
    store = open_store(tmp_path, max_bytes=1000)
    try:
        rid = new_id()
        assert not store.put_behind(rid, walk) and not store.put(rid, walk)
        assert store.row(rid) is None and len(store) == 0
    finally:
        store.close()


def test_a_walk_is_stored_once(tmp_path, walk):
    store = open_store(tmp_path)
    try:
        rid = new_id()
        assert store.put(rid, walk)
        with np.load(store.directory / f"{rid}.npz") as z:
            names = sorted(z.files)
            stored = sum(z[name].nbytes for name in z.files)
        # Before: walk_t, walk_q, … repeated the table's columns (about twice the bytes).
        assert names == ["table"]
        assert stored == walk.table.nbytes
        assert store.row(rid)["nbytes"] == len(walk.json) + walk.table.nbytes
        shown, fresh = store.walk(rid), stored_walk(walk)
        for name in WALK_ARRAYS:  # the same numbers the 3D view plays from memory: exact
            np.testing.assert_array_equal(getattr(shown.simulation, name),
                                          getattr(fresh.simulation, name))
        assert shown.simulation.status == fresh.simulation.status == "steps_done"
    finally:
        store.close()


def test_a_walk_beside_another_table_keeps_its_samples_once(tmp_path, walk):
    # A limit cycle's table is its eigenvalues; its walk is the samples array beside it.
    samples = walk.table
    table = np.array([[0.0, 0.5, 0.0, 0.5]])
    cycle = Output("limit_cycle", b"{}", ("index", "re", "im", "modulus"), table,
                   {"status": "converged", "message": "ok"},
                   WalkContext(walk.walk.model, SLOPE, samples=samples))
    store = open_store(tmp_path)
    try:
        rid = new_id()
        assert store.put(rid, cycle)
        with np.load(store.directory / f"{rid}.npz") as z:
            assert sorted(z.files) == ["samples", "table"]
        shown = store.walk(rid)
        expected = walk_arrays(cycle)
        for name in WALK_ARRAYS:
            np.testing.assert_array_equal(getattr(shown.simulation, name), expected[name])
    finally:
        store.close()


def test_a_walk_stored_in_the_older_layout_still_reads(tmp_path, walk):
    store = open_store(tmp_path)
    try:
        rid = new_id()
        assert store.put(rid, walk)
        # What the store wrote before: the table and the walk's arrays by name, in which
        # the stance foot is marked (so the test sees which arrays were read).
        old = {f"walk_{k}": np.ascontiguousarray(v) for k, v in walk_arrays(walk).items()}
        old["walk_stance_foot"] = old["walk_stance_foot"] + 100.0
        np.savez(store.directory / f"{rid}.npz", table=walk.table, **old)
        shown = store.walk(rid)
        np.testing.assert_array_equal(shown.simulation.stance_foot, old["walk_stance_foot"])
        np.testing.assert_array_equal(shown.simulation.q, old["walk_q"])
        got = store.get(rid)
        assert got is not None and got.json == walk.json
        np.testing.assert_array_equal(got.table, walk.table)
    finally:
        store.close()



def _other(walk: Output) -> Output:
    """``walk`` with another body and table (to tell two results under one id apart)."""
    return Output(walk.kind, walk.json + b" ", walk.columns, walk.table + 1.0, walk.summary,
                  walk.walk)


def test_a_result_put_again_under_its_id_replaces_the_first(tmp_path, walk):
    store = open_store(tmp_path)
    try:
        once, twice = new_id(), new_id()
        assert store.put(once, walk) and store.put(once, _other(walk))
        with store._lock:  # both queued: one batch holds the id twice
            assert store.put_behind(twice, walk) and store.put_behind(twice, _other(walk))
        for rid in (once, twice):
            got = store.get(rid)
            assert got is not None and got.json == walk.json + b" "
            np.testing.assert_array_equal(got.table, walk.table + 1.0)
        assert len(store) == 2
    finally:
        store.close()


def test_the_least_recently_used_results_go_once_the_budget_is_passed(tmp_path, walk):
    size = len(walk.json) + walk.table.nbytes
    store = open_store(tmp_path, max_bytes=2 * size)  # room for two
    try:
        first, second, third = new_id(), new_id(), new_id()
        assert store.put(first, walk) and store.put(second, walk)
        assert store.row(first) is not None  # used: the second is now the oldest
        assert store.put(third, walk)
        assert store.row(second) is None and not list(store.directory.glob(f"{second}.*"))
        assert store.get(first) is not None and store.get(third) is not None
        assert len(store) == 2 and store.nbytes == 2 * size
    finally:
        store.close()
