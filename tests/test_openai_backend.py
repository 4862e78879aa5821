"""OpenAIBackend against a small local `/v1/chat/completions` server (127.0.0.1, ephemeral port, offline)."""

from __future__ import annotations

import base64
import importlib
import json
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import numpy as np
import pytest

pytest.importorskip("openai")

ANSWERS = (
    "The most critical object is a vehicle in the front view, about 15 m ahead in the ego lane.",
    "It is braking and will stay in the ego lane, so it conflicts with the ego vehicle's path.",
    "Keep a safe gap behind the braking vehicle.\nMeta-action: SLOW",
)


@pytest.fixture
def oa(monkeypatch):
    """The openai backend module, with no HTTP proxy in the way of 127.0.0.1."""
    for var in ("HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY", "http_proxy", "https_proxy", "all_proxy"):
        monkeypatch.delenv(var, raising=False)
    return importlib.import_module("covlm_mj.vlm.backends.openai_compat")


class FakeServer:
    """A bounded chat-completions server: checks each request's shape, answers by turn, stops itself."""

    def __init__(self, mode: str = "ok", delay: float = 0.0, lifetime: float = 60.0):
        self.mode, self.delay = mode, delay
        self.requests: list[dict] = []
        self.problems: list[str] = []
        self.in_flight = self.max_in_flight = 0
        self.lock = threading.Lock()
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # quiet
                pass

            def do_POST(self):
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                with server.lock:
                    server.requests.append(
                        {"path": self.path, "auth": self.headers.get("Authorization"), **body}
                    )
                    server.in_flight += 1
                    server.max_in_flight = max(server.max_in_flight, server.in_flight)
                try:
                    time.sleep(server.delay)
                    status, reply = server.respond(self.path, body)
                finally:
                    with server.lock:
                        server.in_flight -= 1
                data = json.dumps(reply).encode()
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

        class Server(ThreadingHTTPServer):
            daemon_threads = False  # server_close() joins every handler thread: nothing outlives the test

            def handle_error(self, request, client_address):  # a client that timed out hung up: fine
                server.problems.extend(
                    [] if server.mode == "slow" else [f"handler error for {client_address}"]
                )

        self.httpd = Server(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"
        self.thread = threading.Thread(
            target=self.httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True
        )
        self.thread.start()
        self.timer = threading.Timer(lifetime, self.stop)  # never outlives a hung test
        self.timer.daemon = True
        self.timer.start()

    def check(self, body: dict) -> int:
        """The turn (0, 1, 2) of a well-formed request; records anything malformed."""
        msgs = body.get("messages", [])
        turn = (len(msgs) - 2) // 2
        if len(msgs) != 2 + 2 * turn or not 0 <= turn <= 2:
            self.problems.append(f"history of {len(msgs)} messages")
        roles = [m["role"] for m in msgs]
        if roles != ["system"] + ["user", "assistant"] * turn + ["user"]:
            self.problems.append(f"roles {roles}")
        for k, m in enumerate(msgs):
            has_image = isinstance(m["content"], list) and any(
                p.get("type") == "image_url" for p in m["content"]
            )
            if has_image != (k == 1):
                self.problems.append(f"image part in message {k}: {has_image}")
        if msgs and isinstance(msgs[1]["content"], list):
            url = msgs[1]["content"][0]["image_url"]["url"]
            png = np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8)
            image = cv2.imdecode(png, cv2.IMREAD_COLOR)
            if not url.startswith("data:image/png;base64,") or image is None or image.shape != (64, 192, 3):
                self.problems.append("bad image")
        for k in range(turn):  # earlier answers are resent verbatim
            if msgs[2 + 2 * k]["content"] != ANSWERS[k]:
                self.problems.append(f"answer {k} not resent")
        if body.get("temperature") != 0 or body.get("model") != "test-vlm" or body.get("max_tokens") != 64:
            self.problems.append(
                f"options {body.get('temperature')} {body.get('model')} {body.get('max_tokens')}"
            )
        return max(0, min(turn, 2))

    def respond(self, path: str, body: dict) -> tuple[int, dict]:
        if path != "/v1/chat/completions":
            self.problems.append(f"path {path}")
            return 404, {"error": {"message": "not found"}}
        turn = self.check(body)
        if self.mode == "error":
            return 500, {"error": {"message": "boom", "type": "server_error"}}
        if self.mode == "malformed":
            return 200, {
                "id": "x",
                "object": "chat.completion",
                "created": 0,
                "model": "test-vlm",
                "choices": [],
            }
        message = {"role": "assistant", "content": ANSWERS[turn]}
        return 200, {
            "id": "cmpl-1", "object": "chat.completion", "created": 0, "model": "test-vlm",
            "choices": [{"index": 0, "message": message, "finish_reason": "stop"}],
            "usage": {"prompt_tokens": 10, "completion_tokens": 10, "total_tokens": 20},
        }  # fmt: skip

    def stop(self) -> None:
        self.timer.cancel()
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture
def server_factory():
    servers: list[FakeServer] = []

    def make(**kw) -> FakeServer:
        servers.append(FakeServer(**kw))
        return servers[-1]

    yield make
    for s in servers:
        s.stop()


def make_queries(n: int):
    from covlm_mj.vlm.backends.base import Query
    from covlm_mj.vlm.prompts import DrivingContext

    rng = np.random.default_rng(5)
    return [
        Query(rng.integers(0, 12, (6, 16, 32), dtype=np.uint8), DrivingContext(25.0, "RIGHT", 30.0), stream=k)
        for k in range(n)
    ]


def backend_for(oa, url: str, **kw):
    opts = dict(model="test-vlm", base_url=url, max_tokens=64, image_height=32, timeout=5.0, max_retries=0)
    opts["guided_choice"] = "off"  # the three turns only (test_openai_guided_choice asks for the label)
    return oa.OpenAIBackend(**{**opts, **kw})


def test_three_turns_with_history_and_image_once(oa, server_factory, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    server = server_factory(delay=0.1)
    backend = backend_for(oa, server.url, max_workers=4)
    dialogues = backend.query(make_queries(4))
    backend.close()
    assert server.problems == []
    assert len(server.requests) == 12  # 4 conversations x 3 turns
    assert {r["auth"] for r in server.requests} == {"Bearer EMPTY"}
    assert sorted(len(r["messages"]) for r in server.requests) == [2] * 4 + [4] * 4 + [6] * 4
    assert server.max_in_flight > 1  # the conversations ran concurrently
    for d in dialogues:
        assert not d.fallback, d.error
        assert d.answers() == list(ANSWERS)
        assert d.meta_action.name == "SLOW" and d.parsed
        assert [m.image for m in d.messages] == [True] + [False] * 5
    assert backend.stats.queries == 4 and backend.stats.fallbacks == 0 and backend.stats.unparsed == 0


def test_api_key_from_environment(oa, server_factory, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-test")
    server = server_factory()
    backend_for(oa, server.url).query(make_queries(1))
    assert {r["auth"] for r in server.requests} == {"Bearer sk-test"}


def test_http_500_gives_counted_fallbacks(oa, server_factory):
    server = server_factory(mode="error")
    backend = backend_for(oa, server.url)
    dialogues = backend.query(make_queries(2))
    assert all(d.fallback and d.meta_action.name == "IDLE" for d in dialogues)
    assert backend.stats.fallbacks == 2 and backend.stats.queries == 2
    assert "InternalServerError" in backend.stats.errors[0] and "boom" in backend.stats.errors[0]
    assert len(server.requests) == 2 and server.problems == []  # turn 1 of each conversation, no retries


def test_malformed_reply_gives_fallbacks_then_previous_plan(oa, server_factory):
    good = server_factory()
    backend = backend_for(oa, good.url)
    first = backend.query(make_queries(2))
    assert all(d.meta_action.name == "SLOW" for d in first)
    bad = server_factory(mode="malformed")
    backend.client = backend_for(oa, bad.url).client
    second = backend.query(make_queries(2))
    assert all(d.fallback for d in second) and backend.stats.fallbacks == 2
    assert [d.meta_action.name for d in second] == ["SLOW", "SLOW"]  # each stream reuses its last plan
    assert "malformed" in backend.stats.errors[0]


def test_server_down_gives_fallbacks(oa):
    with socket.socket() as s:  # a port that nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    backend = backend_for(oa, f"http://127.0.0.1:{port}/v1", timeout=2.0)
    start = time.perf_counter()
    dialogues = backend.query(make_queries(3))
    assert time.perf_counter() - start < 10
    assert all(d.fallback for d in dialogues) and backend.stats.fallbacks == 3 and backend.stats.queries == 3


def test_timeout_gives_fallbacks(oa, server_factory):
    server = server_factory(mode="slow", delay=5.0)
    backend = backend_for(oa, server.url, timeout=0.2)
    start = time.perf_counter()
    dialogues = backend.query(make_queries(1))
    assert time.perf_counter() - start < 3.0  # gave up long before the server's 5 s
    assert dialogues[0].fallback and "Timeout" in backend.stats.errors[0]


def test_image_data_url_round_trip(oa):
    image = np.zeros((8, 24, 3), np.uint8)
    image[:, :8] = (0, 0, 142)  # vehicle blue
    url = oa.image_data_url(image)
    assert url.startswith("data:image/png;base64,")
    decoded = cv2.imdecode(np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8), cv2.IMREAD_COLOR)
    assert (cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB) == image).all()  # PNG keeps class colours exact
    assert oa.image_data_url(image, "jpeg").startswith("data:image/jpeg;base64,")
    with pytest.raises(ValueError):
        oa.image_data_url(image, "gif")


class HangingServer:
    """Accepts TCP connections and never answers (a server stuck behind its accept queue); stops itself."""

    def __init__(self, lifetime: float = 30.0):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(64)
        self.sock.settimeout(0.1)
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}/v1"
        self.connections: list[socket.socket] = []
        self.end = time.monotonic() + lifetime
        self.thread = threading.Thread(target=self._accept, daemon=True)
        self.thread.start()

    def _accept(self) -> None:
        while time.monotonic() < self.end:
            try:
                conn, _ = self.sock.accept()
            except (TimeoutError, OSError):
                continue
            self.connections.append(conn)  # held open, never read or answered

    def stop(self) -> None:
        self.end = 0.0
        self.thread.join(timeout=2)
        for c in self.connections:
            c.close()
        self.sock.close()


def test_circuit_breaker_bounds_a_hanging_server(oa, caplog):
    import logging

    server = HangingServer()
    try:
        backend = backend_for(
            oa, server.url, timeout=0.3, deadline_s=0.5, breaker_failures=2, breaker_cooldown_s=60.0
        )
        start = time.perf_counter()
        with caplog.at_level(logging.WARNING):
            for _ in range(20):
                dialogues = backend.query(make_queries(2))
                assert all(d.fallback for d in dialogues)
        elapsed = time.perf_counter() - start
        backend.close()
    finally:
        server.stop()
    assert elapsed < 6.0  # two queries wait for their 0.5 s deadline, 18 skip the server (20 x 0.5 s without)
    assert backend.stats.queries == 40 and backend.stats.fallbacks == 40
    assert backend.breaker.times_opened == 1 and len(server.connections) <= 4
    said = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    # the breaker said so once, with the URL (a loaded machine may also name it in the first failure, when
    # the 0.5 s deadline fires before the client's 0.3 s timeout)
    assert sum(server.url in m and "in a row" in m for m in said) == 1
    assert len(said) <= 3  # not a line per failed query


def test_breaker_half_opens_after_the_cooldown_and_closes_on_success(oa):
    now = [0.0]
    breaker = oa.CircuitBreaker("http://vlm:8000/v1", failures=2, cooldown_s=10.0, clock=lambda: now[0])
    breaker.record(False, "ConnectError")
    breaker.check()  # one failure: still closed
    breaker.record(False, "ConnectError")
    with pytest.raises(oa.CircuitOpen, match="vlm:8000"):
        breaker.check()
    now[0] = 10.5
    breaker.check()  # cooldown over: one query may go through
    breaker.record(False, "ConnectError")  # it failed: open again for another cooldown
    with pytest.raises(oa.CircuitOpen):
        breaker.check()
    now[0] = 21.0
    breaker.check()
    breaker.record(True)
    assert breaker.opened_at is None and breaker.consecutive == 0 and breaker.times_opened == 2


def test_training_with_the_server_down_stops_with_one_line(oa, tmp_path, capsys):
    """The breaker keeps a dead server cheap; the fallback-rate limit ends the unguided run."""
    from test_bad_input import run_cli
    from test_train import TINY

    with socket.socket() as s:  # a port that nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    sets = [*TINY, f"guidance.base_url=http://127.0.0.1:{port}/v1", "guidance.embedding=hashing"]
    sets += ["guidance.every_n_steps=1", "guidance.fallback_window=20", "guidance.model=test-vlm"]
    args = ["train", "--backend", "openai", "--timesteps", "1024", "--run-dir", str(tmp_path / "run")]
    start = time.perf_counter()
    code, _, err = run_cli([*args, *[a for s in sets for a in ("--set", s)]], tmp_path, capsys)
    assert time.perf_counter() - start < 60
    lines = [line for line in err.strip().splitlines() if line.startswith("error:")]
    assert code == 2 and len(lines) == 1, err
    assert "fell back in 20 of the last 20 queries" in lines[0] and f"127.0.0.1:{port}" in err
    assert (tmp_path / "run" / "checkpoint.zip").is_file()  # what it had learned is kept


def test_guided_openai_plans_get_the_semantic_fallback(oa, server_factory, monkeypatch):
    """make_guidance gives free-text backends the MiniLM fallback: a plan no rule reads still decides."""
    from covlm_mj.vlm.config import GuidanceConfig
    from covlm_mj.vlm.guidance import make_guidance

    server = server_factory()
    monkeypatch.setattr(server, "respond", lambda path, body: (200, _reply("Nip into the left lane.")))
    cfg = GuidanceConfig(backend="openai", base_url=server.url, model="test-vlm", max_new_tokens=64)
    guidance = make_guidance(cfg)
    assert guidance.backend.plan_fallback is not None
    (dialogue,) = guidance.backend.query(make_queries(1))
    assert dialogue.meta_action.name == "LEFT" and dialogue.parsed and not dialogue.fallback
    hashing = make_guidance(GuidanceConfig(backend="openai", base_url=server.url, embedding="hashing"))
    assert hashing.backend.plan_fallback is None  # no sentence embedder, no semantic fallback
    assert make_guidance(GuidanceConfig(backend="seg")).backend.plan_fallback is None  # templated plans


def _reply(text: str) -> dict:
    message = {"role": "assistant", "content": text}
    return {
        "id": "cmpl-1", "object": "chat.completion", "created": 0, "model": "test-vlm",
        "choices": [{"index": 0, "message": message, "finish_reason": "stop"}],
    }  # fmt: skip
