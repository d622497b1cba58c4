"""A walk stored by the worker that computed it: its files written there, only its row
committed by the server; the same files, row and body as a result the server's writer
stores, and files a crash left without a row removed by the next start."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from server.api.convert import Output
from server.state.results import ORPHAN_AGE, Written, new_id, written
from tests.server.stores import open_store, three_step_walk


@pytest.fixture(scope="module")
def walk() -> Output:
    return three_step_walk()


def test_a_result_written_by_its_worker_is_the_one_the_store_would_write(tmp_path, walk):
    store = open_store(tmp_path)
    try:
        by_worker, by_server = new_id(), new_id()
        kept = written(store.directory, by_worker, walk, store.max_bytes)
        assert isinstance(kept, Written) and kept.kept and kept.json == walk.json
        assert kept.table.size == 0  # the arrays stay in the worker's files
        assert store.put_behind(by_worker, kept)
        assert store.put_behind(by_server, walk)
        a, b = store.get(by_worker), store.get(by_server)
        assert a is not None and b is not None
        assert a.json == b.json == walk.json  # byte for byte
        assert np.array_equal(a.table, b.table)  # every float exactly
        assert a.columns == b.columns and a.summary == b.summary and a.kind == b.kind
        assert store.row(by_worker)["nbytes"] == store.row(by_server)["nbytes"]
        wa, wb = store.walk(by_worker), store.walk(by_server)
        assert wa is not None and wb is not None
        assert np.array_equal(wa.simulation.q, wb.simulation.q)
        assert wa.model == wb.model and wa.terrain.to_dict() == wb.terrain.to_dict()
    finally:
        store.close()


def test_a_result_too_large_for_the_store_leaves_no_files(tmp_path, walk):
    store = open_store(tmp_path, max_bytes=1000)
    try:
        rid = new_id()
        kept = written(store.directory, rid, walk, store.max_bytes)
        assert not kept.kept
        assert not store.put_behind(rid, kept)
        assert list(store.directory.iterdir()) == []
        assert store.row(rid) is None
    finally:
        store.close()


def test_a_start_removes_files_a_crash_left_without_their_row(tmp_path, walk):
    store = open_store(tmp_path)
    committed, orphan, fresh = new_id(), new_id(), new_id()
    assert store.put_behind(committed, walk)
    store.close()
    store.engine.dispose()
    # The worker wrote these, then the server died before committing their rows.
    for rid in (orphan, fresh):
        written(store.directory, rid, walk, store.max_bytes)
    old = time.time() - 2 * ORPHAN_AGE
    for path in store.directory.glob(f"{orphan}.*"):
        os.utime(path, (old, old))
    store = open_store(tmp_path)
    try:
        assert not list(store.directory.glob(f"{orphan}.*"))  # removed
        # Young files may be a live server's whose row is an instant away: kept.
        assert sorted(p.suffix for p in store.directory.glob(f"{fresh}.*")) == [".json",
                                                                               ".npz"]
        got = store.get(committed)
        assert got is not None and got.json == walk.json
    finally:
        store.close()
