"""Test helpers for the 3D view: example walks, a bare websocket viser client, pixels."""

from __future__ import annotations

import asyncio
import shutil
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from gaitcore import Blocks, CompassGait, Slope, SteppingStones, from_drake, simulate
from tests.reference import PASSIVE_FIXED_POINT

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
#: Drake's passive fixed point on the 0.0525 rad slope (README reference values).
PASSIVE = list(PASSIVE_FIXED_POINT)
#: Risers halfway between the passive gait's footholds, 2.8 cm down each: a staircase
#: the passive walker descends (found by trying heights; 2 cm and 3.5 cm trip it).
EDGES = 0.27 + 0.536 * np.arange(8)


def passive_walk(terrain, steps: int = 6):
    model = CompassGait.goswami()
    q0, dq0 = from_drake(PASSIVE)
    return model, simulate(model, q0, dq0, terrain=terrain, steps=steps)


def slope() -> Slope:
    return Slope(0.0525)


def stairs() -> Blocks:
    return Blocks(edges=np.r_[-5.0, EDGES, 60.0], heights=-0.028 * np.arange(EDGES.size + 1))


def stones() -> SteppingStones:
    return SteppingStones(starts=np.r_[-1.0, EDGES[:-1] + 0.1], ends=np.r_[0.17, EDGES[1:] - 0.1],
                          heights=-0.028 * np.arange(EDGES.size))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(predicate: Callable[[], object], timeout: float = 30.0, what: str = "") -> object:
    """Poll until ``predicate()`` is truthy (a readiness wait, not a speed assertion)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout} s waiting for {what or predicate}")


def decode_frame(raw: bytes) -> list[dict]:
    """One server → client websocket frame of viser 1.1.1 (see ``infra._message_producer``):
    [u64 msgpack size][u64 compressed size][zstd msgpack][binary buffers]."""
    import msgspec
    import zstandard

    size = int.from_bytes(raw[:8], "little")
    compressed = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16:16 + compressed], max_output_size=size)
    return list(msgspec.msgpack.decode(inner)["messages"])


def decode_recording(data: bytes) -> dict:
    """A ``.viser`` file: [u64 size][zstd([u64 msgpack size][msgpack][buffers])]."""
    import msgspec
    import zstandard

    size = int.from_bytes(data[:8], "little")
    inner = zstandard.ZstdDecompressor().decompress(data[8:], max_output_size=size)
    n = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8:8 + n])


class WsClient:
    """A bare viser client: speaks the pinned subprotocol, sends one camera report (viser
    registers a client on its first camera message) and records every message received."""

    def __init__(self, port: int, path: str = ""):
        import viser

        self.url = f"ws://127.0.0.1:{port}{path}"
        self.subprotocol = f"viser-v{viser.__version__}"
        self.messages: list[dict] = []
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self._loop = asyncio.new_event_loop()
        self._ws = None
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True)
        self._thread.start()
        asyncio.run_coroutine_threadsafe(self._main(), self._loop)
        assert self._ready.wait(20.0), "websocket did not connect"

    async def _main(self) -> None:
        import msgspec
        import websockets
        from viser._messages import ViewerCameraMessage

        async with websockets.connect(self.url, subprotocols=[self.subprotocol],
                                      max_size=None) as ws:
            self._ws = ws
            camera = ViewerCameraMessage(
                wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.5, 3.0), fov=1.0, near=0.01,
                far=100.0, image_height=480, image_width=640, look_at=(0.0, 0.5, 0.0),
                up_direction=(0.0, 1.0, 0.0))
            await ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
            self._ready.set()
            try:
                async for raw in ws:
                    with self._lock:
                        self.messages.extend(decode_frame(raw))
            except websockets.ConnectionClosed:
                pass
        self._closed.set()

    def snapshot(self) -> list[dict]:
        with self._lock:
            return list(self.messages)

    def named(self, type_: str, name: str) -> list[dict]:
        return [m for m in self.snapshot() if m["type"] == type_ and m.get("name") == name]

    def close(self) -> None:
        if self._ws is not None and not self._closed.is_set():
            asyncio.run_coroutine_threadsafe(self._ws.close(), self._loop).result(10.0)
            self._closed.wait(10.0)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10.0)


# -- browser ------------------------------------------------------------------------------
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu",
                 "--disable-background-networking", "--disable-quic", "--no-first-run",
                 "--disable-component-update", "--disable-sync"]


def chromium() -> str | None:
    return shutil.which("chromium")


def hue_counts(png: bytes, box: tuple[int, int, int, int]) -> dict[str, int]:
    """Pixels inside ``box = (x0, y0, x1, y1)`` whose hue is that of the stance leg
    (blue), swing leg (orange) or terrain (green), saturated enough to be scene colour
    rather than the white background, grey grid or anti-aliasing."""
    import io

    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("HSV"), dtype=float)
    x0, y0, x1, y1 = box
    hsv = img[y0:y1, x0:x1]
    hue, sat, val = hsv[..., 0] * 360.0 / 255.0, hsv[..., 1] / 255.0, hsv[..., 2] / 255.0
    solid = (sat > 0.45) & (val > 0.2)

    def near(h: float, tol: float) -> int:
        d = np.abs((hue - h + 180.0) % 360.0 - 180.0)
        return int(np.count_nonzero(solid & (d < tol)))

    return {"stance": near(222.0, 12.0), "swing": near(29.0, 9.0), "terrain": near(92.0, 14.0)}
