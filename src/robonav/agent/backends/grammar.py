"""GBNF grammars that constrain a local model's reply to one valid-shaped JSON object.

The decision grammar admits only the actions valid at this step, planner names from the
registry, and numbers from the agent's limits (:class:`robonav.limits.AgentLimits`): a velocity
from ``velocity_range`` in steps of ``VELOCITY_STEP``, a margin from [``margin_floor_m``,
``margin_max_m``] in steps of ``MARGIN_STEP_M``, each one of a finite list of literals, and a
short reasoning string. Two forms:

* ``full``: ``{"action", "planner", "velocity", "safety_strategy", "safety_margin_m",
  "reasoning"}`` with optional spaces and up to ``REASONING_MAX_CHARS`` of reasoning;
* ``compact`` (the small local model's): no spaces, no ``safety_strategy`` (the margin says it),
  reasoning up to ``COMPACT_REASONING_MAX_CHARS``: about 30 tokens a reply, each generated token
  costing a forward pass of the model.

Shape is guaranteed by llama.cpp's sampler; meaning (tool order, repeated failures) is still
checked by the guardrails, which is why a grammar-constrained reply can still be refused.
"""

from __future__ import annotations

import json

from robonav.limits import DEFAULT_AGENT_LIMITS, STRATEGIES, AgentLimits

REASONING_MAX_CHARS = 60
COMPACT_REASONING_MAX_CHARS = 16
VELOCITY_STEP = 0.05
MARGIN_STEP_M = 0.01
GRAMMAR_STYLES = ("full", "compact")


def _lit(s: str) -> str:
    """A GBNF string literal for ``s``."""
    return json.dumps(s)


def _alt(values) -> str:
    return " | ".join(_lit(json.dumps(v)) for v in values)


def _steps(lo: float, hi: float, step: float) -> list[str]:
    """Decimal literals from ``lo`` to ``hi`` (both included) in steps of ``step``, shortest form."""
    n = int(round((hi - lo) / step))
    vals = sorted({round(lo + k * step, 4) for k in range(n + 1)} | {round(hi, 4)})
    return [f"{v:g}" for v in vals if lo - 1e-9 <= v <= hi + 1e-9]


def velocity_literals(limits: AgentLimits = DEFAULT_AGENT_LIMITS) -> list[str]:
    """The velocity scales a reply may give, as literals (``VELOCITY_STEP`` apart)."""
    return _steps(*limits.velocity_range, VELOCITY_STEP)


def margin_literals(limits: AgentLimits = DEFAULT_AGENT_LIMITS) -> list[str]:
    """The safety margins [m] a reply may give, as literals (``MARGIN_STEP_M`` apart)."""
    return _steps(limits.margin_floor_m, limits.margin_max_m, MARGIN_STEP_M)


def number_rules(limits: AgentLimits = DEFAULT_AGENT_LIMITS) -> str:
    """``vel`` and ``margin`` as alternatives of the literals the limits allow."""
    vel, mar = velocity_literals(limits), margin_literals(limits)
    return ("vel ::= " + " | ".join(_lit(v) for v in vel) + "\n"
            + "margin ::= " + " | ".join(_lit(v) for v in mar) + "\n")


def _common(style: str) -> str:
    n = REASONING_MAX_CHARS if style == "full" else COMPACT_REASONING_MAX_CHARS
    return ("\nws ::= " + ('[ ]?' if style == "full" else '""') + "\n"
            + f'str ::= "\\"" char{{0,{n}}} "\\""\n'
            + 'char ::= [^"\\\\\\x00-\\x1f]\n')


def decision_grammar(allowed_actions, planners, limits: AgentLimits = DEFAULT_AGENT_LIMITS,
                     style: str = "full") -> str:
    """GBNF for a decision reply restricted to ``allowed_actions``, ``planners`` and ``limits``."""
    if style not in GRAMMAR_STYLES:
        raise ValueError(f"grammar style {style!r} (valid: {', '.join(GRAMMAR_STYLES)})")
    rules = []
    simple = [a for a in allowed_actions if a != "plan"]
    alts = []
    if "plan" in allowed_actions:
        alts.append("plan")
        strategy = '"\\"safety_strategy\\":" ws strategy "," ws ' if style == "full" else ""
        rules.append(
            'plan ::= "{" ws "\\"action\\":" ws "\\"plan\\"," ws "\\"planner\\":" ws planner "," ws '
            '"\\"velocity\\":" ws vel "," ws ' + strategy
            + '"\\"safety_margin_m\\":" ws margin "," ws "\\"reasoning\\":" ws str ws "}"')
        rules.append("planner ::= " + _alt(planners))
        if style == "full":
            rules.append("strategy ::= " + _alt(STRATEGIES))
    if simple:
        alts.append("simple")
        rules.append('simple ::= "{" ws "\\"action\\":" ws action "," ws "\\"reasoning\\":" ws str ws "}"')
        rules.append("action ::= " + _alt(simple))
    rules.insert(0, "root ::= " + " | ".join(alts))
    return "\n".join(rules) + "\n" + number_rules(limits) + _common(style)


def scene_analysis_grammar(object_ids) -> str:
    """GBNF for the Scene Analysis Prompt's reply about the given object ids."""
    ids = list(object_ids) or ["none"]
    return "\n".join([
        'root ::= "{" ws "\\"obstacle_analysis\\":" ws "[" ws (item ("," ws item){0,%d})? ws "]," ws '
        '"\\"workspace_summary\\":" ws str "," ws "\\"safe_to_move\\":" ws bool ws "}"' % max(0, len(ids) - 1),
        'item ::= "{" ws "\\"id\\":" ws oid "," ws "\\"risk\\":" ws risk ws "}"',
        "oid ::= " + _alt(ids),
        "risk ::= " + _alt(("low", "medium", "high")),
        'bool ::= "true" | "false"',
    ]) + "\n" + _common("full")


def decision_schema(allowed_actions, planners) -> dict:
    """JSON schema of a decision reply restricted to ``allowed_actions`` and ``planners`` (for
    servers that constrain ``response_format={"type": "json_object", "schema": ...}``)."""
    props = {"action": {"type": "string", "enum": list(allowed_actions)}}
    required = ["action"]
    if "plan" in allowed_actions:
        props.update({
            "planner": {"type": "string", "enum": list(planners)},
            "velocity": {"type": "number"},
            "safety_strategy": {"type": "string", "enum": list(STRATEGIES)},
            "safety_margin_m": {"type": "number"},
        })
        if list(allowed_actions) == ["plan"]:
            required += ["planner", "velocity", "safety_strategy", "safety_margin_m"]
    props["reasoning"] = {"type": "string", "maxLength": REASONING_MAX_CHARS}
    required.append("reasoning")
    return {"type": "object", "properties": props, "required": required}


def scene_analysis_schema(object_ids) -> dict:
    """JSON schema of the Scene Analysis Prompt's reply."""
    return {"type": "object", "properties": {
        "obstacle_analysis": {"type": "array", "items": {"type": "object", "properties": {
            "id": {"type": "string", "enum": list(object_ids) or ["none"]},
            "risk": {"type": "string", "enum": ["low", "medium", "high"]}}, "required": ["id", "risk"]}},
        "workspace_summary": {"type": "string", "maxLength": REASONING_MAX_CHARS},
        "safe_to_move": {"type": "boolean"}}, "required": ["obstacle_analysis", "workspace_summary", "safe_to_move"]}
