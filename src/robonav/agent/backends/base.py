"""The decision-backend interface and the name registry.

Every backend answers one question per step: given the prompt of this step (or, for the
offline ``rules`` policy, the state itself), what is the next decision? LLM backends return raw
text (:class:`Completion`) that the agent checks with the guardrails; the rules policy returns a
proposal dict that passes the same checks.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

from robonav.limits import DEFAULT_AGENT_LIMITS, AgentLimits


@dataclass(frozen=True)
class Completion:
    """One LLM call: the raw text (None on failure), its latency, and what went wrong.

    ``transport`` is True when no reply came back at all (timeout, connection refused, HTTP
    error), as opposed to a reply that came back and was unusable.
    """

    text: str | None
    latency_s: float
    error: str | None = None
    transport: bool = False
    #: CPU time of the calling thread [s] (an in-process model computing in this thread: its time
    #: on an idle core, whatever else loads the machine); None when not measured (remote models)
    cpu_s: float | None = None


@dataclass(frozen=True)
class DecisionSpace:
    """The values valid at this step: used by grammar-constrained backends to limit the reply."""

    allowed_actions: tuple[str, ...]
    planners: tuple[str, ...]
    limits: AgentLimits = DEFAULT_AGENT_LIMITS
    #: the (planner, velocity scale, margin [m]) plans that already failed in this episode (each
    #: rounded to 4 decimals, as ``Decision.params``): the guardrails refuse them, so a backend that
    #: decodes field by field does not offer them
    failed: frozenset = frozenset()


class LLMBackend(ABC):
    """An LLM behind the chat-messages protocol."""

    name: str = "llm"
    is_llm: bool = True
    #: the Decision-Making Prompt's form (``robonav.agent.prompts.PROMPT_STYLES``): ``full`` for
    #: hosted models, ``compact`` for small local ones
    prompt_style: str = "full"

    @property
    def model(self) -> str | None:
        return None

    def describe(self) -> dict[str, Any]:
        """What the run record says about this backend (never a credential)."""
        return {"backend": self.name, "model": self.model}

    @abstractmethod
    def complete(self, messages: list[dict], *, space: DecisionSpace | None, timeout_s: float,
                 task: str = "decision", seed: int = 0) -> Completion:
        """Send ``messages``; return within about ``timeout_s`` seconds whatever happened."""

    def close(self) -> None:
        pass


def timed(fn, *args, **kwargs) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0
