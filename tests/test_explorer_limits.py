"""Bounded work per explorer request: kernels compiled in the background (NumPy path meanwhile, a cap),
fits stopped past their time limit, slow-sending sockets closed."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest

from shadelab.models import get_model
from shadelab.surfaces.explorer import api, server, views


def test_kernel_gate_serves_numpy_while_compiling_and_respects_its_cap():
    gate = server.KernelGate(limit=1)
    lights = [api.LightSpec(direction=(0.5, 0.5, 0.7)).build()]
    a = get_model("blinn", n=37.0)
    b = get_model("blinn", n=37.0, kd=[0.1, 0.2, 0.3])  # RGB kd: another kernel variant
    assert gate.backend(a, lights) == "numpy"  # queued, answered by NumPy now
    for _ in range(600):
        if gate.stats()["ready"] == 1:
            break
        time.sleep(0.05)
    assert gate.stats() == {"ready": 1, "compiling": 0, "limit": 1}
    assert gate.backend(a, lights) == "auto"
    assert gate.backend(b, lights) == "numpy" and gate.stats()["compiling"] == 0  # cap reached: not queued
    # the two paths agree (the reason the NumPy path may stand in)
    k = views.render_sphere(a, lights, size=24, backend="auto").hdr
    n = views.render_sphere(a, lights, size=24, backend="numpy").hdr
    np.testing.assert_allclose(k, n, rtol=1e-10, atol=1e-13)


def test_kernel_gate_compiles_in_a_worker_process_then_loads_the_kernel(monkeypatch):
    # the requests answered during a compilation must not wait for its GIL: the gate has a worker
    # process compile the frames' kernel (float64, the request's lights) into the disk cache
    import shadelab.kernels as kernels

    calls = []
    real = kernels.precompile_start

    def recording(models, dtype=np.float64, **kw):
        calls.append(([m.family.name for m in models], np.dtype(dtype), kw))
        return real(models, dtype, **kw)

    monkeypatch.setattr(kernels, "precompile_start", recording)
    gate = server.KernelGate(limit=1)
    lights = [api.LightSpec(direction=(0.5, 0.5, 0.7)).build(), api.LightSpec(direction=(-0.5, 0.5, 0.7)).build()]
    model = get_model("ward", alpha_x=0.21)
    assert gate.backend(model, lights) == "numpy"
    for _ in range(1200):
        if gate.stats()["ready"] == 1:
            break
        time.sleep(0.05)
    assert gate.stats()["ready"] == 1 and gate.backend(model, lights) == "auto"
    assert calls == [(["ward"], np.dtype(np.float64), {"lights": 2, "workers": 1, "background": True})]


def test_closing_the_kernel_gate_stops_its_worker_and_loads_nothing(tmp_path, monkeypatch):
    # a server shutting down stops the compilation it started; the model is neither ready nor failed
    monkeypatch.setenv("SHADELAB_KERNEL_CACHE", str(tmp_path))  # cold: the worker has seconds of work
    gate = server.KernelGate(limit=2)
    lights = [api.LightSpec(direction=(0.5, 0.5, 0.7)).build()]
    model = get_model("sgd")
    assert gate.backend(model, lights) == "numpy"
    for _ in range(600):
        if gate._compiling is not None:
            break
        time.sleep(0.01)
    worker = gate._compiling._procs[0]
    gate.close()
    for _ in range(600):
        if not gate.stats()["compiling"]:
            break
        time.sleep(0.01)
    assert worker.poll() is not None and gate.stats() == {"ready": 0, "compiling": 0, "limit": 2}
    assert not gate.failed


def test_fit_past_its_time_limit_is_stopped_with_422():
    worker = server.FitWorker(limit=0.05)
    body = api.FitRequest.model_validate({"model": {"name": "cook_torrance"}, "target": {"name": "blinn"},
                                          "starts": 4}).model_dump()
    try:
        with pytest.raises(api.ApiError) as info:
            worker.run(body)
        assert info.value.status == 422 and "stopped after 0.05 s" in str(info.value)
        assert worker._proc is None  # killed; the next fit starts a fresh worker
        worker.limit = 120.0
        body["starts"] = 1
        result = worker.run({**body, "model": {"name": "blinn", "options": {}, "params": {}}})
        assert result["residual"] < 1e-6  # blinn fitted to blinn
    finally:
        worker.stop()


def test_slow_header_sockets_are_closed(monkeypatch):
    from shadelab.surfaces.commands.explore import bind, make_server

    monkeypatch.setattr(api, "HEADER_SECONDS", 0.5)
    sock = bind("127.0.0.1", 0)
    srv = make_server(sock, warmup=False)
    thread = threading.Thread(target=srv.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    try:
        for _ in range(200):
            if srv.started:
                break
            time.sleep(0.02)
        port = sock.getsockname()[1]
        slow = socket.create_connection(("127.0.0.1", port))
        slow.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # never finishes its headers
        slow.settimeout(5)
        t0 = time.monotonic()
        assert slow.recv(100) == b""  # closed by the server
        assert time.monotonic() - t0 < 3
        slow.close()
        ok = socket.create_connection(("127.0.0.1", port))
        ok.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        ok.settimeout(5)
        assert ok.recv(100).startswith(b"HTTP/1.1 200")
        ok.close()
    finally:
        srv.should_exit = True
        thread.join(10)
        sock.close()
