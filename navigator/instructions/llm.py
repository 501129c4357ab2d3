"""Instruction breakdown by a chat model behind any OpenAI-compatible endpoint.

Standard library only (``urllib``). The request is ``POST {base_url}/chat/completions``
with the paper's prompt, ``"Break this down into steps."``, followed by the navigation
component; the numbered or bulleted list in the reply becomes the steps. The API key is
sent as ``Authorization: Bearer KEY`` and never appears in a repr, log or error message.
"""

from __future__ import annotations

import json
import os
import re
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Mapping
from dataclasses import dataclass

from clipnav.sim.errors import ClipNavError, ConfigError

PROMPT = "Break this down into steps."
ENV_BASE_URL = "CLIPNAV_LLM_BASE_URL"
ENV_MODEL = "CLIPNAV_LLM_MODEL"
ENV_API_KEY = "CLIPNAV_LLM_API_KEY"
ENV_FALLBACK_API_KEY = "OPENAI_API_KEY"
ENV_TIMEOUT = "CLIPNAV_LLM_TIMEOUT_S"
DEFAULT_BASE_URL = "https://api.openai.com/v1"
HOW_TO = (
    f"set {ENV_BASE_URL} to an OpenAI-compatible server (e.g. http://127.0.0.1:8000/v1; "
    f"default {DEFAULT_BASE_URL}), {ENV_MODEL} to its model name and {ENV_API_KEY} (or "
    f"{ENV_FALLBACK_API_KEY}) if it needs a key, or use the 'steps' breakdown"
)
_LIST_ITEM = re.compile(r"^\s*(?:step\s*\d+\s*[:.)-]|\d+\s*[.):]|[-*\u2022])\s*(.+?)\s*$", re.I)


class LLMError(ClipNavError):
    """The language model could not be reached or gave an answer that has no steps."""


@dataclass(frozen=True, repr=False)
class LLMConfig:
    """Where the chat model lives.

    base_url: the API root, e.g. ``http://127.0.0.1:8000/v1`` (``/chat/completions`` is
    appended unless already there). api_key: None for servers without authentication.
    timeout_s: seconds allowed for connecting and for each read of the reply.
    """

    base_url: str
    model: str
    api_key: str | None = None
    timeout_s: float = 30.0

    def __post_init__(self) -> None:
        parsed = urllib.parse.urlparse(self.base_url)
        if parsed.scheme not in ("http", "https") or not parsed.netloc:
            raise ConfigError(
                f"LLM base_url must be an http(s) URL such as http://127.0.0.1:8000/v1, "
                f"got {_safe_url(self.base_url)!r}"
            )
        if not self.model.strip():
            raise ConfigError(f"LLM model name is empty; {HOW_TO}")
        if not self.timeout_s > 0:
            raise ConfigError(f"LLM timeout_s must be > 0 seconds, got {self.timeout_s!r}")

    def __repr__(self) -> str:
        key = None if self.api_key is None else "'***'"
        return (
            f"LLMConfig(base_url={_safe_url(self.base_url)!r}, model={self.model!r}, "
            f"api_key={key}, timeout_s={self.timeout_s!r})"
        )

    @property
    def endpoint(self) -> str:
        url = self.base_url.rstrip("/")
        return url if url.endswith("/chat/completions") else url + "/chat/completions"

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> LLMConfig:
        """Read CLIPNAV_LLM_BASE_URL (default OpenAI), CLIPNAV_LLM_MODEL (required),
        CLIPNAV_LLM_API_KEY (else OPENAI_API_KEY, else none), CLIPNAV_LLM_TIMEOUT_S."""
        env = os.environ if environ is None else environ
        model = env.get(ENV_MODEL, "").strip()
        if not model:
            raise LLMError(f"{ENV_MODEL} is not set; {HOW_TO}")
        timeout_text = env.get(ENV_TIMEOUT, "30")
        try:
            timeout_s = float(timeout_text)
        except ValueError:
            raise ConfigError(
                f"{ENV_TIMEOUT} must be a number of seconds, got {timeout_text!r}"
            ) from None
        return cls(
            base_url=env.get(ENV_BASE_URL, "").strip() or DEFAULT_BASE_URL,
            model=model,
            api_key=env.get(ENV_API_KEY) or env.get(ENV_FALLBACK_API_KEY) or None,
            timeout_s=timeout_s,
        )


def _safe_url(url: str) -> str:
    """The URL without any ``user:password@`` part."""
    parsed = urllib.parse.urlparse(url)
    if parsed.username is None and parsed.password is None:
        return url
    return parsed._replace(netloc=parsed.hostname or "").geturl()


def _redact(text: str, key: str | None) -> str:
    return text.replace(key, "***") if key else text


def chat(config: LLMConfig, prompt: str) -> str:
    """Send one user message and return the reply's text (``choices[0].message.content``)."""
    body = {
        "model": config.model,
        "messages": [{"role": "user", "content": prompt}],
        "temperature": 0,
    }
    headers = {"Content-Type": "application/json", "Accept": "application/json"}
    if config.api_key:
        headers["Authorization"] = f"Bearer {config.api_key}"
    url = config.endpoint
    shown = _safe_url(url)
    request = urllib.request.Request(url, data=json.dumps(body).encode(), headers=headers)
    try:
        with urllib.request.urlopen(request, timeout=config.timeout_s) as response:
            raw = response.read()
    except urllib.error.HTTPError as exc:
        detail = _redact(exc.read(300).decode("utf-8", "replace"), config.api_key)
        raise LLMError(
            f"LLM endpoint {shown} answered HTTP {exc.code}: {detail!r}; {HOW_TO}"
        ) from None
    except (TimeoutError, urllib.error.URLError, OSError) as exc:
        reason = exc.reason if isinstance(exc, urllib.error.URLError) else exc
        if isinstance(reason, TimeoutError):
            raise LLMError(
                f"LLM endpoint {shown} did not answer within {config.timeout_s} s; raise "
                f"{ENV_TIMEOUT}, or {HOW_TO}"
            ) from None
        message = _redact(str(reason), config.api_key)
        raise LLMError(f"cannot reach LLM endpoint {shown} ({message}); {HOW_TO}") from None
    try:
        content = json.loads(raw)["choices"][0]["message"]["content"]
    except (ValueError, KeyError, IndexError, TypeError):
        snippet = _redact(raw[:200].decode("utf-8", "replace"), config.api_key)
        raise LLMError(
            f"LLM endpoint {shown} did not return a chat completion "
            f"(expected choices[0].message.content): {snippet!r}"
        ) from None
    if not isinstance(content, str):
        raise LLMError(f"LLM endpoint {shown} returned non-text content {type(content).__name__}")
    return content


def parse_steps(reply: str) -> tuple[str, ...]:
    """Steps from a reply: its numbered/bulleted items, or else its non-empty lines.

    Preambles such as "Sure, here are the steps:" are ignored when list items exist.
    """
    lines = [line.strip() for line in reply.splitlines() if line.strip()]
    items = [m.group(1) for m in map(_LIST_ITEM.match, lines) if m]
    steps = items or [line for line in lines if not line.endswith(":")]
    return tuple(s.strip().strip("*").strip() for s in steps if s.strip().strip("*").strip())


def break_into_steps(nc: str, config: LLMConfig) -> tuple[str, ...]:
    """Ask the model to break a navigation component into steps (the paper's prompt)."""
    reply = chat(config, f"{PROMPT}\n{nc}")
    steps = parse_steps(reply)
    if not steps:
        raise LLMError(f"LLM reply has no steps: {reply[:200]!r}")
    return steps
