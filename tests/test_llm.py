"""OpenAI-compatible LLM breakdown against a local http.server (navigator/instructions/llm.py)."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import pytest
from clipnav.navigator.instructions import break_down
from clipnav.navigator.instructions.llm import (
    PROMPT,
    LLMConfig,
    LLMError,
    break_into_steps,
    parse_steps,
)
from clipnav.sim.errors import ConfigError

KEY = "sk-test-SECRET-0123456789"
REPLY = (
    "Sure! Here are the steps:\n"
    "1. Walk to the second bedroom on the right.\n"
    "2. Enter the bathroom inside it.\n"
)


@dataclass
class FakeServer:
    url: str
    requests: list[dict[str, Any]] = field(default_factory=list)
    reply: str = REPLY
    status: int = 200
    delay_s: float = 0.0
    raw_body: bytes | None = None


@pytest.fixture
def server() -> Iterator[FakeServer]:
    state = FakeServer(url="")

    class Handler(BaseHTTPRequestHandler):
        def do_POST(self) -> None:  # noqa: N802 - http.server's naming
            length = int(self.headers["Content-Length"])
            state.requests.append(
                {
                    "path": self.path,
                    "headers": dict(self.headers),
                    "body": json.loads(self.rfile.read(length)),
                }
            )
            time.sleep(state.delay_s)
            body = state.raw_body
            if body is None:
                message = {"role": "assistant", "content": state.reply}
                body = json.dumps({"choices": [{"index": 0, "message": message}]}).encode()
            try:
                self.send_response(state.status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)
            except (BrokenPipeError, ConnectionResetError):
                pass  # the client gave up (timeout test)

        def log_message(self, *args: object) -> None:
            pass

    httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    httpd.daemon_threads = True
    httpd.block_on_close = False
    state.url = f"http://127.0.0.1:{httpd.server_address[1]}/v1"
    thread = threading.Thread(target=httpd.serve_forever, args=(0.05,), daemon=True)
    thread.start()
    yield state
    httpd.shutdown()
    httpd.server_close()


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_steps_parsed_and_request_carries_prompt_model_and_key(server: FakeServer) -> None:
    config = LLMConfig(base_url=server.url, model="tiny-llm", api_key=KEY, timeout_s=5)
    nc = "go to the bathroom inside the second bedroom on the right"
    steps = break_into_steps(nc, config)
    assert steps == (
        "Walk to the second bedroom on the right.",
        "Enter the bathroom inside it.",
    )
    (request,) = server.requests
    assert request["path"] == "/v1/chat/completions"
    assert request["headers"]["Authorization"] == f"Bearer {KEY}"
    assert request["headers"]["Content-Type"] == "application/json"
    assert request["body"]["model"] == "tiny-llm"
    assert request["body"]["messages"] == [{"role": "user", "content": f"{PROMPT}\n{nc}"}]
    assert PROMPT == "Break this down into steps."


def test_break_down_with_llm_shortens_steps(server: FakeServer) -> None:
    config = LLMConfig(base_url=server.url + "/", model="m", timeout_s=5)
    text = "Go to the bathroom inside the second bedroom on the right and replace the towel"
    bd = break_down(text, method="llm", llm=config)
    assert bd.method == "llm"
    assert bd.ac == "replace the towel"
    assert bd.keyphrases == ("walk to the second bedroom", "enter the bathroom inside it")
    assert "Authorization" not in server.requests[0]["headers"]  # no key: no header


def test_from_env(monkeypatch: pytest.MonkeyPatch, server: FakeServer) -> None:
    env = {
        "CLIPNAV_LLM_BASE_URL": server.url,
        "CLIPNAV_LLM_MODEL": "m",
        "OPENAI_API_KEY": "fallback-key",
        "CLIPNAV_LLM_TIMEOUT_S": "2.5",
    }
    config = LLMConfig.from_env(env)
    assert config == LLMConfig(server.url, "m", "fallback-key", 2.5)
    assert LLMConfig.from_env({**env, "CLIPNAV_LLM_API_KEY": KEY}).api_key == KEY
    default = LLMConfig.from_env({"CLIPNAV_LLM_MODEL": "m"})
    assert default.endpoint == "https://api.openai.com/v1/chat/completions"
    assert default.api_key is None
    with pytest.raises(LLMError, match="CLIPNAV_LLM_MODEL is not set; set CLIPNAV_LLM_BASE_URL"):
        LLMConfig.from_env({})
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    assert LLMConfig.from_env() == config


def test_unreachable_endpoint_fails_fast_without_leaking_the_key() -> None:
    url = f"http://127.0.0.1:{closed_port()}/v1"
    config = LLMConfig(base_url=url, model="m", api_key=KEY, timeout_s=5)
    start = time.perf_counter()
    with pytest.raises(LLMError) as info:
        break_into_steps("go to the kitchen", config)
    assert time.perf_counter() - start < 2.0
    message = str(info.value)
    assert message.startswith(f"cannot reach LLM endpoint {url}/chat/completions (")
    assert "CLIPNAV_LLM_BASE_URL" in message and "CLIPNAV_LLM_MODEL" in message
    assert KEY not in message
    assert info.value.__cause__ is None and info.value.__context__ is not None
    assert KEY not in repr(config) and KEY not in str(config)
    assert "api_key='***'" in repr(config)


def test_timeout_is_honoured(server: FakeServer) -> None:
    server.delay_s = 3.0
    config = LLMConfig(base_url=server.url, model="m", api_key=KEY, timeout_s=0.3)
    start = time.perf_counter()
    with pytest.raises(
        LLMError, match=r"did not answer within 0\.3 s; raise CLIPNAV_LLM_TIMEOUT_S"
    ):
        break_into_steps("go to the kitchen", config)
    assert time.perf_counter() - start < 2.0


def test_http_error_is_reported_with_the_key_redacted(server: FakeServer) -> None:
    server.status = 401
    server.raw_body = json.dumps({"error": f"Incorrect API key provided: {KEY}"}).encode()
    config = LLMConfig(base_url=server.url, model="m", api_key=KEY, timeout_s=5)
    with pytest.raises(LLMError, match="answered HTTP 401") as info:
        break_into_steps("go to the kitchen", config)
    assert KEY not in str(info.value) and "***" in str(info.value)


def test_reply_that_is_not_a_chat_completion(server: FakeServer) -> None:
    server.raw_body = b'{"result": "nope"}'
    config = LLMConfig(base_url=server.url, model="m", timeout_s=5)
    with pytest.raises(LLMError, match=r"did not return a chat completion"):
        break_into_steps("go to the kitchen", config)
    server.raw_body = None
    server.reply = "  \n "
    with pytest.raises(LLMError, match="LLM reply has no steps"):
        break_into_steps("go to the kitchen", config)


@pytest.mark.parametrize(
    ("reply", "steps"),
    [
        ("1. Go to the hall\n2) Enter the kitchen", ("Go to the hall", "Enter the kitchen")),
        (
            "- Go to the hall\n* Enter the kitchen\n• Stop",
            ("Go to the hall", "Enter the kitchen", "Stop"),
        ),
        (
            "Step 1: Go to the hall\nStep 2: Enter the kitchen",
            ("Go to the hall", "Enter the kitchen"),
        ),
        ("Here you go:\n1. **Go to the hall**\n\nThat's it!", ("Go to the hall",)),
        ("Go to the hall\nEnter the kitchen", ("Go to the hall", "Enter the kitchen")),
    ],
)
def test_parse_steps(reply: str, steps: tuple[str, ...]) -> None:
    assert parse_steps(reply) == steps


def test_config_validation() -> None:
    with pytest.raises(ConfigError, match="must be an http"):
        LLMConfig(base_url="localhost:8000", model="m")
    with pytest.raises(ConfigError, match="timeout_s must be > 0"):
        LLMConfig(base_url="http://127.0.0.1:1/v1", model="m", timeout_s=0)
    with pytest.raises(ConfigError, match="model name is empty"):
        LLMConfig(base_url="http://127.0.0.1:1/v1", model=" ")
    shown = repr(LLMConfig(base_url="http://user:pw@127.0.0.1:1/v1", model="m"))
    assert "pw" not in shown and "api_key=None" in shown


def test_break_down_with_llm_keeps_only_stop_hints_after_the_last_step(
    server: FakeServer,
) -> None:
    config = LLMConfig(base_url=server.url, model="m", timeout_s=5)
    bd = break_down("Turn left, walk into the bathroom and stop near the sink.", "llm", llm=config)
    assert bd.keyphrases == ("walk to the second bedroom", "enter the bathroom inside it")
    assert [(h.kind, h.value, h.keyphrase_index) for h in bd.hints] == [("stop", "the sink", 2)]
