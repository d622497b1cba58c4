"""The server's side of a worker's pipe: messages cut from the bytes as they arrive, in
whatever pieces, exactly as ``Connection.recv`` would read them."""

from __future__ import annotations

import multiprocessing as mp
import struct
import threading

import numpy as np
import pytest

from server.compute.workers import _Frames

MESSAGES = [("progress", {"done": 1}), ("done", b"x" * 300_000),
            ("done", np.arange(5000.0)), ("error", "ValueError: é")]


def written_by_a_connection(messages: list[object]) -> bytes:
    """The bytes ``Connection.send`` writes for ``messages``, read off the other end."""
    reader, writer = mp.Pipe(duplex=False)
    chunks: list[bytes] = []
    fd = reader.fileno()

    def drain() -> None:
        import os

        while data := os.read(fd, 65536):
            chunks.append(data)

    t = threading.Thread(target=drain)
    t.start()
    for m in messages:
        writer.send(m)
    writer.close()
    t.join()
    reader.close()
    return b"".join(chunks)


def same(a: object, b: object) -> bool:
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and np.array_equal(a, b)
    return a == b


@pytest.mark.parametrize("piece", [1, 3, 4, 5, 4096, 65536, 10**7])
def test_messages_in_any_pieces_come_out_whole_and_in_order(piece):
    data = written_by_a_connection(MESSAGES)
    frames, got = _Frames(), []
    for i in range(0, len(data), piece):
        got += frames.feed(data[i:i + piece])
    assert len(got) == len(MESSAGES)
    assert all(same(g, m) for g, m in zip(got, MESSAGES, strict=True))
    assert frames.feed(b"") == []  # nothing left over


def test_the_long_length_form_is_read():
    # Messages over 2 GiB carry -1 and an 8-byte length; the same form for a short body.
    import pickle

    body = pickle.dumps(("done", 42))
    data = struct.pack("!i", -1) + struct.pack("!Q", len(body)) + body
    frames = _Frames()
    assert frames.feed(data[:7]) == [] and frames.feed(data[7:]) == [("done", 42)]
