"""Any OpenAI-compatible chat server (vLLM, LMDeploy, SGLang, a hosted API) as the CO-CoT VLM.

The panorama (`compose_panorama` of `Query.views`, 6H x 2H) goes as a base64 PNG (or JPEG) `image_url`
part of the first user message; every turn resends the whole history (system, user 1 + image, answer 1,
...), so the server needs no session state. The batch's conversations run concurrently in a thread pool;
decoding is greedy (`temperature=0`). Any failure (timeout, HTTP error, server down, a reply without
text) raises inside `_query`, and `VLMBackend.query` turns it into counted fallback plans. Then, where
the server honours it (vLLM), the meta-action is taken by guided choice over the five labels as the
continuation of the plan's `Meta-action:` (`guided_choice="auto"`, the default; `guided_choice.py`); a
failed choice request keeps the free-text parse and is counted (`stats.choice_failures`). Connecting
has its own short timeout, a whole query (three turns) a total deadline, and a circuit breaker stops
calling a server that failed `breaker_failures` queries in a row for `breaker_cooldown_s` seconds (said
once, with the URL), so a dead server costs a run a few seconds, not a timeout per query.

The server does its own image preprocessing (for InternVL: the same dynamic tiling, 12 tiles + thumbnail
for a 6 x 448 by 2 x 448 panorama). Launch lines (GPU machine; then point `base_url` at it)::

    vllm serve OpenGVLab/InternVL3-1B --trust-remote-code --max-model-len 8192 --port 8000
    # -> OpenAIBackend(model="OpenGVLab/InternVL3-1B", base_url="http://HOST:8000/v1")
    lmdeploy serve api_server OpenGVLab/InternVL3-1B --server-port 23333
    # -> OpenAIBackend(model="OpenGVLab/InternVL3-1B", base_url="http://HOST:23333/v1")
    python -m sglang.launch_server --model-path OpenGVLab/InternVL3-1B --port 30000 --trust-remote-code
    # -> OpenAIBackend(model="OpenGVLab/InternVL3-1B", base_url="http://HOST:30000/v1")

The paper's own checkpoint `OpenGVLab/Mini-InternVL2-1B-DA-DriveLM` can be served the same way by
LMDeploy or vLLM builds that still support InternVL2 remote code (`--trust-remote-code`).
"""

from __future__ import annotations

import base64
import logging
import os
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor, wait
from typing import Any

import cv2
import numpy as np

from covlm_mj.vlm.backends.base import Query, VLMBackend
from covlm_mj.vlm.backends.guided_choice import GuidedChoice
from covlm_mj.vlm.dialogue import Dialogue, Message, converse
from covlm_mj.vlm.panorama import compose_panorama
from covlm_mj.vlm.prompts import Prompts

log = logging.getLogger(__name__)


class CircuitOpen(ConnectionError):
    """The breaker is open: the server failed too often lately and is not called for a while."""

    quiet = True  # the breaker said so when it opened; each skipped query is only counted


class CircuitBreaker:
    """Opens after `failures` consecutive failed queries, for `cooldown_s`; then lets one query through
    (half-open) and closes again on its success."""

    def __init__(self, url: str, failures: int = 3, cooldown_s: float = 30.0, clock=time.monotonic):
        self.url, self.failures, self.cooldown_s, self.clock = url, max(1, failures), cooldown_s, clock
        self.consecutive = 0
        self.opened_at: float | None = None
        self.times_opened = 0

    def check(self) -> None:
        """Raise CircuitOpen while the breaker is open."""
        if self.opened_at is not None and self.clock() - self.opened_at < self.cooldown_s:
            left = self.cooldown_s - (self.clock() - self.opened_at)
            raise CircuitOpen(
                f"not calling {self.url} for another {left:.0f} s ({self.consecutive} failures)"
            )

    def record(self, ok: bool, error: str = "") -> None:
        """Count a query's outcome; open (and say so, once per opening) after too many failures."""
        if ok:
            if self.opened_at is not None:
                log.warning("VLM server %s answers again; calling it for every query", self.url)
            self.consecutive, self.opened_at = 0, None
            return
        self.consecutive += 1
        if self.consecutive >= self.failures and (
            self.opened_at is None or self.clock() - self.opened_at >= self.cooldown_s
        ):
            if self.opened_at is None:
                log.warning(
                    "VLM server %s failed %d queries in a row (%s): using fallback plans, retrying every "
                    "%.0f s", self.url, self.consecutive, error, self.cooldown_s,
                )  # fmt: skip
            self.opened_at = self.clock()
            self.times_opened += 1


def image_data_url(image: np.ndarray, fmt: str = "png", jpeg_quality: int = 90) -> str:
    """An (h, w, 3) RGB uint8 image as a `data:image/...;base64,` URL (PNG keeps class colours exact)."""
    fmt = fmt.lower()
    if fmt not in ("png", "jpeg", "jpg"):
        raise ValueError(f"image format must be png or jpeg, not {fmt!r}")
    params = [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality] if fmt != "png" else [cv2.IMWRITE_PNG_COMPRESSION, 1]
    ok, buf = cv2.imencode("." + fmt, cv2.cvtColor(image, cv2.COLOR_RGB2BGR), params)
    if not ok:
        raise RuntimeError(f"cannot encode the panorama as {fmt}")
    mime = "png" if fmt == "png" else "jpeg"
    return f"data:image/{mime};base64,{base64.b64encode(buf.tobytes()).decode('ascii')}"


def openai_messages(history: Sequence[Message], image_url: str) -> list[dict[str, Any]]:
    """Our history as chat-completions messages; the image part goes with the message marked `image`."""
    out: list[dict[str, Any]] = []
    for m in history:
        if m.image:
            content: Any = [
                {"type": "image_url", "image_url": {"url": image_url}},
                {"type": "text", "text": m.content},
            ]
        else:
            content = m.content
        out.append({"role": m.role, "content": content})
    return out


class OpenAIBackend(VLMBackend):
    """CO-CoT through `/v1/chat/completions` of an OpenAI-compatible server, one request per turn."""

    name = "openai"

    def __init__(
        self,
        model: str = "OpenGVLab/InternVL3-1B",
        prompts: Prompts | None = None,
        *,
        base_url: str = "http://localhost:8000/v1",
        api_key: str | None = None,
        timeout: float = 30.0,
        connect_timeout: float = 3.0,
        deadline_s: float = 60.0,
        breaker_failures: int = 3,
        breaker_cooldown_s: float = 30.0,
        max_retries: int = 1,
        max_workers: int = 8,
        max_tokens: int = 256,
        image_height: int = 448,
        image_format: str = "png",
        labels: bool = True,
        extra_body: dict[str, Any] | None = None,
        guided_choice: str = "auto",
        client: Any = None,
    ):
        super().__init__(prompts)
        self.model = self.model_id = model
        self.max_tokens = max_tokens
        self.image_height = image_height
        self.image_format = image_format
        self.labels = labels
        self.extra_body = extra_body
        self.base_url = base_url
        self.deadline_s = deadline_s
        self._deadline = float("inf")  # of the query in flight
        self.breaker = CircuitBreaker(base_url, breaker_failures, breaker_cooldown_s)
        self.choice = GuidedChoice(guided_choice, base_url)
        if client is None:
            from openai import OpenAI, Timeout  # Timeout: httpx's (or httpx2's), re-exported

            key = api_key if api_key is not None else os.environ.get("OPENAI_API_KEY", "EMPTY")
            limits = Timeout(timeout, connect=min(connect_timeout, timeout))
            client = OpenAI(base_url=base_url, api_key=key, timeout=limits, max_retries=max_retries)
        self.client = client
        self._pool = ThreadPoolExecutor(max_workers=max(1, max_workers), thread_name_prefix="covlm-openai")

    def panorama_url(self, query: Query) -> str:
        """The query's panorama as a data URL."""
        pano = compose_panorama(query.views, self.image_height, self.labels)
        return image_data_url(pano, self.image_format)

    def complete(
        self, history: Sequence[Message], image_url: str, max_tokens: int | None = None,
        extra: dict[str, Any] | None = None,
    ) -> str:  # fmt: skip
        """One chat completion for one conversation (`extra`: request fields beside `extra_body`); raises
        on an empty or malformed reply."""
        body = {**(self.extra_body or {}), **(extra or {})}
        kwargs: dict[str, Any] = {"extra_body": body} if body else {}
        response = self.client.chat.completions.create(
            model=self.model, messages=openai_messages(history, image_url), temperature=0.0,
            max_tokens=max_tokens or self.max_tokens, **kwargs,
        )  # fmt: skip
        choices = getattr(response, "choices", None)
        if not choices:
            raise ValueError(f"malformed reply from {self.model}: no choices")
        message = getattr(choices[0], "message", None)
        text = getattr(message, "content", None)
        if not isinstance(text, str):
            raise ValueError(f"malformed reply from {self.model}: no text in the first choice")
        return text.strip()

    def ask(self, histories: list[list[Message]], images: Sequence[Any]) -> list[str]:
        """One turn for every conversation of the batch, concurrently (the `converse` callback); raises
        TimeoutError once the query's total deadline has passed."""
        futures = [self._pool.submit(self.complete, h, url) for h, url in zip(histories, images, strict=True)]
        left = self._deadline - time.monotonic()
        _, pending = wait(futures, timeout=max(left, 0.0))
        if pending:
            for f in pending:
                f.cancel()
            raise TimeoutError(f"query deadline of {self.deadline_s:g} s passed ({self.base_url})")
        return [f.result() for f in futures]  # re-raises the first failure

    def _query(self, queries: list[Query]) -> list[Dialogue]:
        self.breaker.check()
        self._deadline = time.monotonic() + self.deadline_s
        try:
            urls = list(self._pool.map(self.panorama_url, queries))
            contexts = [q.context for q in queries]
            dialogues = converse(self.ask, self.prompts, contexts, urls, self.name, self.plan_fallback)
            if self.choice.flavour is not None:  # asked for, and not yet refused by this server
                self.choose(dialogues, urls)
        except Exception as err:
            self.breaker.record(False, f"{type(err).__name__}: {err}")
            raise
        self.breaker.record(True)
        return dialogues

    def choose(self, dialogues: Sequence[Dialogue], urls: Sequence[str]) -> None:
        """Guided choice of every dialogue's meta-action, concurrently, within the query's deadline; a
        request that fails or is late leaves its free-text parse (counted, the first failure logged)."""
        system = self.prompts.system
        futures = [
            self._pool.submit(self.choice.ask, self.complete, system, d, url)
            for d, url in zip(dialogues, urls, strict=True)
        ]
        _, pending = wait(futures, timeout=max(self._deadline - time.monotonic(), 0.0))
        for d, f in zip(dialogues, futures, strict=True):
            error = "deadline passed" if f in pending else f.exception()
            if error is not None:
                f.cancel()
                self.stats.choice_failures += 1
                if "choice" not in self._logged:
                    self._logged.add("choice")
                    log.warning("guided choice request to %s failed (%s): the free-text parse decides "
                                "(further failures are counted)", self.base_url, error)  # fmt: skip
            elif (label := f.result()) is not None:
                self.stats.take_choice(d, label)

    def close(self) -> None:
        """Stop the worker threads and the HTTP client."""
        self._pool.shutdown(wait=False, cancel_futures=True)
        close = getattr(self.client, "close", None)
        if callable(close):
            close()
