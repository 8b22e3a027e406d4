"""``openai``: any OpenAI-compatible chat-completions endpoint through the official client.

Configuration (flag > environment > default):

* base URL: ``--llm-base-url`` / ``OPENAI_BASE_URL`` (default ``https://api.openai.com/v1``);
* API key: ``OPENAI_API_KEY`` (``--llm-api-key`` exists but a key on a command line is visible
  to other users; prefer the environment). Local servers without auth need none;
* model: ``--llm-model`` / ``ROBONAV_LLM_MODEL``; when unset the first id of ``GET /models`` is
  used (a llama.cpp server reports its model there);
* ``--llm-timeout`` seconds per decision step (both attempts together);
* ``--llm-json-mode`` / ``ROBONAV_LLM_JSON_MODE``: ``object`` (default) sends
  ``response_format={"type": "json_object"}`` (OpenAI, DeepSeek, vLLM, llama.cpp accept it);
  ``schema`` adds the step's JSON schema (``{"type": "json_object", "schema": ...}``, the
  llama.cpp-python / Anyscale convention: the server then samples only valid-shaped replies,
  much faster for a small local model); ``off`` sends no response_format.

The client is built with ``max_retries=0``: the agent owns the retry policy (one retry with the
validation error, within the step's deadline), so a slow or dead server costs at most the
timeout. The reply text is checked by the guardrails whatever the server did. The key is never recorded: :meth:`describe` reports the
backend, model and base URL only, and error texts are redacted by the agent.
"""

from __future__ import annotations

import os
import time

import openai

from robonav.agent.backends.base import Completion, DecisionSpace, LLMBackend
from robonav.agent.backends.grammar import decision_schema
from robonav.agent.prompts import resolve_prompt_style
from robonav.errors import InputError
from robonav.text import redact

DEFAULT_BASE_URL = "https://api.openai.com/v1"
DEFAULT_TIMEOUT_S = 30.0
MAX_REPLY_TOKENS = 200
JSON_MODES = ("object", "schema", "off")


class OpenAIBackend(LLMBackend):
    name = "openai"
    OPTIONS = ("base_url", "api_key", "model", "timeout_s", "json_mode", "temperature", "prompt_style")

    def __init__(self, base_url: str | None = None, api_key: str | None = None, model: str | None = None,
                 timeout_s: float | None = None, json_mode: str | None = None, temperature: float = 0.0,
                 prompt_style: str | None = None):
        json_mode = (json_mode or os.environ.get("ROBONAV_LLM_JSON_MODE") or "object").strip().lower()
        if json_mode not in JSON_MODES:
            raise InputError(f"--llm-json-mode {json_mode!r}: expected one of {', '.join(JSON_MODES)}")

        self.base_url = (base_url or os.environ.get("OPENAI_BASE_URL") or DEFAULT_BASE_URL).rstrip("/")
        self._api_key = api_key or os.environ.get("OPENAI_API_KEY") or "not-needed"
        self._model = model or os.environ.get("ROBONAV_LLM_MODEL") or None
        self.timeout_s = float(timeout_s or DEFAULT_TIMEOUT_S)
        self.json_mode = json_mode
        self.temperature = float(temperature)
        self.prompt_style = resolve_prompt_style(prompt_style, "full")   # hosted models: the paper's prompt
        self._client = openai.OpenAI(base_url=self.base_url, api_key=self._api_key, timeout=self.timeout_s,
                                     max_retries=0)
        self._openai = openai

    @property
    def secret(self) -> str | None:
        """The API key, for redaction only."""
        return None if self._api_key == "not-needed" else self._api_key

    @property
    def model(self) -> str | None:
        return self._model

    def describe(self) -> dict:
        return {"backend": self.name, "model": self._model, "base_url": self.base_url, "json_mode": self.json_mode}

    def _resolve_model(self, timeout_s: float) -> str:
        if self._model is None:
            models = self._client.with_options(timeout=max(0.5, timeout_s)).models.list()
            ids = [m.id for m in models.data]
            if not ids:
                raise RuntimeError("the server lists no models; set ROBONAV_LLM_MODEL or --llm-model")
            self._model = ids[0]
        return self._model

    def complete(self, messages: list[dict], *, space: DecisionSpace | None, timeout_s: float,
                 task: str = "decision", seed: int = 0, schema: dict | None = None) -> Completion:
        t0 = time.perf_counter()
        deadline = t0 + max(0.1, float(timeout_s))
        try:
            model = self._resolve_model(deadline - time.perf_counter())
            kwargs = dict(model=model, messages=messages, temperature=self.temperature, max_tokens=MAX_REPLY_TOKENS,
                          seed=seed, timeout=max(0.1, deadline - time.perf_counter()))
            if self.json_mode == "object":
                kwargs["response_format"] = {"type": "json_object"}
            elif self.json_mode == "schema" and space is not None:
                kwargs["response_format"] = {"type": "json_object",
                                             "schema": decision_schema(space.allowed_actions, space.planners)}
            elif self.json_mode == "schema" and schema is not None:
                kwargs["response_format"] = {"type": "json_object", "schema": schema}
            resp = self._client.chat.completions.create(**kwargs)
        except self._openai.APITimeoutError:
            return Completion(None, time.perf_counter() - t0, f"timeout after {timeout_s:g} s", transport=True)
        except self._openai.APIStatusError as e:
            return Completion(None, time.perf_counter() - t0, f"HTTP {e.status_code}: {self._error_text(e.message)}",
                              transport=True)
        except self._openai.APIConnectionError as e:
            return Completion(None, time.perf_counter() - t0, f"connection error: {self._error_text(e)}", transport=True)
        except Exception as e:  # malformed body and the like: the server answered something unusable
            return Completion(None, time.perf_counter() - t0, f"{type(e).__name__}: {self._error_text(e)}",
                              transport=True)
        latency = time.perf_counter() - t0
        try:
            text = resp.choices[0].message.content
        except (AttributeError, IndexError, TypeError):
            return Completion(None, latency, "reply has no choices[0].message.content")
        if text is None:
            return Completion(None, latency, "reply content is empty")
        return Completion(str(text), latency)

    def _error_text(self, e, max_chars: int = 200) -> str:
        """An error's text with the key (and any piece of it) redacted, then cut."""
        return redact(str(e), [self.secret])[:max_chars]

    def close(self) -> None:
        try:
            self._client.close()
        except Exception:
            pass
