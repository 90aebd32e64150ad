"""Renders release the GIL, and Ctrl-C interrupts them."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np

import phongref
from conftest import bits, sphere_scene

AREA = """
[[light]]
kind = "rect"
corner = [-0.5, 3.0, -0.5]
edge_u = [1.0, 0.0, 0.0]
edge_v = [0.0, 0.0, 1.0]
samples = {n}
"""


def test_the_main_thread_runs_during_a_render_in_another():
    """A render of about a second in a thread; the main thread keeps
    ticking. Were the GIL held, it would stall for the whole render."""
    scene = phongref.Scene.from_toml(sphere_scene(width=256, height=192, lights=AREA.format(n=64)))
    result = {}
    worker = threading.Thread(target=lambda: result.update(image=phongref.render(scene, threads=1)))
    start = time.perf_counter()
    worker.start()
    ticks, last, longest = 0, time.perf_counter(), 0.0
    while worker.is_alive():
        now = time.perf_counter()
        longest, last, ticks = max(longest, now - last), now, ticks + 1
        time.sleep(0.001)
    worker.join()
    took = time.perf_counter() - start
    assert took > 0.3, f"the render took only {took:.3f} s: too short to tell"
    assert longest < 0.2 and ticks > 50, (longest, ticks, took)
    assert np.array_equal(bits(result["image"]), bits(phongref.render(scene, threads=1)))


def test_sigint_raises_keyboard_interrupt_within_a_second(tmp_path):
    """SIGINT sent to a subprocess in the middle of a long render (about a
    minute) raises KeyboardInterrupt there within a second."""
    scene = tmp_path / "long.toml"
    scene.write_text(sphere_scene(width=320, height=240, spp=16, lights=AREA.format(n=1024)))
    child = textwrap.dedent(
        f"""
        import sys, time, phongref
        scene = phongref.load_scene({str(scene)!r})
        print("rendering", flush=True)
        start = time.time()
        try:
            phongref.render(scene)
            print("finished", time.time() - start, flush=True)
        except KeyboardInterrupt:
            print("interrupted", time.time(), flush=True)
        """
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", child], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "rendering"
        time.sleep(0.5)
        sent = time.time()
        os.kill(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    word, when = out.split()
    assert word == "interrupted", out
    latency = float(when) - sent
    print(f"KeyboardInterrupt {latency * 1e3:.0f} ms after SIGINT")
    assert 0 <= latency < 1.0
