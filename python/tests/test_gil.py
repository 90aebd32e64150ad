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


def _child(code, timeout=60, limit_bytes=None):
    """Runs Python `code` in a subprocess (under an address-space limit
    when given); returns (returncode, stdout, stderr)."""
    def limit():
        if limit_bytes:
            import resource

            resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=limit,
    )
    return done.returncode, done.stdout, done.stderr


def test_an_interrupted_render_stops_its_work(tmp_path):
    """After KeyboardInterrupt the render's threads have stopped: the
    process uses (almost) no CPU in the second that follows, where a
    render left running in the background would use a core or two."""
    scene = tmp_path / "long.toml"
    scene.write_text(sphere_scene(width=320, height=240, spp=16, lights=AREA.format(n=1024)))
    child = f"""
        import os, signal, threading, time, phongref
        scene = phongref.load_scene({str(scene)!r})
        threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        try:
            phongref.render(scene, threads=2)
            print("finished")
        except KeyboardInterrupt:
            before = time.process_time()
            time.sleep(1.0)
            print("interrupted", time.process_time() - before)
        """
    code, out, err = _child(child)
    assert code == 0, err
    word, cpu = out.split()
    assert word == "interrupted", out
    assert float(cpu) < 0.2, f"{cpu} s of CPU in the second after the interrupt"


def test_work_that_cannot_fit_is_a_memory_error(tmp_path):
    """A sphere of 67 million triangles under a 4 GiB address-space limit:
    render and raster raise MemoryError with the estimate, before they
    allocate (no abort of the interpreter)."""
    lights = ""
    text = sphere_scene(lights=lights).replace(
        "[[object]]", "[[object]]\ntessellation = { kind = \"uv\", stacks = 4096, slices = 8192 }", 1
    )
    scene = tmp_path / "huge.toml"
    scene.write_text(text)
    child = f"""
        import phongref
        scene = phongref.load_scene({str(scene)!r})
        for call in (lambda: phongref.raster(scene, "gouraud"), lambda: phongref.render(scene, tessellate=True)):
            try:
                call()
                print("rendered")
            except MemoryError as e:
                print("MemoryError", "_".join(str(e).split()[:4]))
        """
    code, out, err = _child(child, limit_bytes=4 << 30)
    assert code == 0, err
    assert out.split() == [
        "MemoryError",
        "raster_needs_an_estimated",
        "MemoryError",
        "render_needs_an_estimated",
    ], out
