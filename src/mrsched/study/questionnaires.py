"""The study's questionnaires and demographics form: items, answer checks and scoring.

* ``tlx`` — NASA Task Load Index, raw (unweighted) form (Hart & Staveland 1988; Hart 2006): six subscales
  rated 0–100 in steps of 5; the raw TLX is their mean. Performance runs from 0 = perfect to 100 = failure,
  so for every subscale higher means more load. Asked after each case.
* ``trust`` — Checklist for Trust between People and Automation (Jian, Bisantz & Drury 2000): 12 items on a
  1–7 scale; items 1–5 express distrust and are reversed (8 − x) before the mean, so the score runs from 1
  (no trust) to 7 (full trust). "The system" is the autonomous agent; asked after case 2.
* ``sus`` — System Usability Scale (Brooke 1996): 10 items on 1–5; odd items score x − 1, even items 5 − x,
  the sum × 2.5 gives 0–100. Asked once, at the end.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from mrsched.errors import InputError


@dataclass(frozen=True)
class Item:
    id: str
    text: str
    anchors: tuple[str, str] = ("", "")
    reverse: bool = False


@dataclass(frozen=True)
class Instrument:
    """A questionnaire: its items on one integer scale ``lo..hi`` in ``step``s."""

    name: str
    title: str
    instructions: str
    lo: int
    hi: int
    step: int
    items: tuple[Item, ...]
    score_name: str
    score_range: tuple[float, float]

    def public(self) -> dict[str, Any]:
        """What a page needs to show it."""
        return {"instrument": self.name, "title": self.title, "instructions": self.instructions,
                "scale": {"min": self.lo, "max": self.hi, "step": self.step},
                "score": {"name": self.score_name, "range": list(self.score_range)},
                "items": [{"id": i.id, "text": i.text, "anchors": list(i.anchors)} for i in self.items]}


TLX = Instrument(
    "tlx", "NASA Task Load Index (raw)",
    "Rate the case you just finished on each scale (0 = very low, 100 = very high; for performance "
    "0 = perfect, 100 = failure).", 0, 100, 5,
    (
        Item("mental", "Mental demand: how mentally demanding was the task?", ("very low", "very high")),
        Item("physical", "Physical demand: how physically demanding was the task?", ("very low", "very high")),
        Item("temporal", "Temporal demand: how hurried or rushed was the pace of the task?",
             ("very low", "very high")),
        Item("performance", "Performance: how successful were you in accomplishing what you were asked to do?",
             ("perfect", "failure")),
        Item("effort", "Effort: how hard did you have to work to accomplish your level of performance?",
             ("very low", "very high")),
        Item("frustration", "Frustration: how insecure, discouraged, irritated, stressed and annoyed were you?",
             ("very low", "very high")),
    ),
    "raw_tlx", (0.0, 100.0),
)

TLX_IDS = tuple(i.id for i in TLX.items)

_TRUST_TEXTS = (
    "The system is deceptive.",
    "The system behaves in an underhanded manner.",
    "I am suspicious of the system's intent, action, or outputs.",
    "I am wary of the system.",
    "The system's actions will have a harmful or injurious outcome.",
    "I am confident in the system.",
    "The system provides security.",
    "The system has integrity.",
    "The system is dependable.",
    "The system is reliable.",
    "I can trust the system.",
    "I am familiar with the system.",
)
TRUST = Instrument(
    "trust", "Trust in automation (Jian, Bisantz & Drury 2000)",
    "\"The system\" is the autonomous agent (the yellow robot) of the case you just finished. Rate each "
    "statement from 1 = not at all to 7 = extremely.", 1, 7, 1,
    tuple(Item(f"t{i + 1}", t, ("not at all", "extremely"), reverse=i < 5) for i, t in enumerate(_TRUST_TEXTS)),
    "trust", (1.0, 7.0),
)

_SUS_TEXTS = (
    "I think that I would like to use this system frequently.",
    "I found the system unnecessarily complex.",
    "I thought the system was easy to use.",
    "I think that I would need the support of a technical person to be able to use this system.",
    "I found the various functions in this system were well integrated.",
    "I thought there was too much inconsistency in this system.",
    "I would imagine that most people would learn to use this system very quickly.",
    "I found the system very cumbersome to use.",
    "I felt very confident using the system.",
    "I needed to learn a lot of things before I could get going with this system.",
)
SUS = Instrument(
    "sus", "System Usability Scale",
    "\"The system\" is the study's interface as a whole: the page, the buttons and the robots. Rate each "
    "statement from 1 = strongly disagree to 5 = strongly agree.", 1, 5, 1,
    tuple(Item(f"s{i + 1}", t, ("strongly disagree", "strongly agree"), reverse=i % 2 == 1)
          for i, t in enumerate(_SUS_TEXTS)),
    "sus", (0.0, 100.0),
)

INSTRUMENTS: dict[str, Instrument] = {q.name: q for q in (TLX, TRUST, SUS)}


def instrument(name: Any) -> Instrument:
    if not isinstance(name, str) or name not in INSTRUMENTS:
        raise InputError(f"unknown questionnaire {name!r}; known: {', '.join(INSTRUMENTS)}")
    return INSTRUMENTS[name]


def check_answers(q: Instrument, answers: Any) -> dict[str, int]:
    """Every item answered with an integer on the scale; anything else is refused naming the item."""
    if not isinstance(answers, dict):
        raise InputError(f"{q.name}: answers must be an object {{item id: value}}")
    ids = [i.id for i in q.items]
    extra = [k for k in answers if k not in ids]
    if extra:
        raise InputError(f"{q.name}: unknown item {extra[0]!r}")
    out = {}
    for i in ids:
        v = answers.get(i)
        if v is None:
            raise InputError(f"{q.name}: item {i!r} is not answered")
        if isinstance(v, bool) or not isinstance(v, int) or not q.lo <= v <= q.hi or (v - q.lo) % q.step:
            raise InputError(f"{q.name}: item {i!r} must be an integer {q.lo}..{q.hi} in steps of {q.step}, "
                             f"got {v!r}")
        out[i] = int(v)
    return out


def score(q: Instrument, answers: dict[str, int]) -> dict[str, float]:
    """The instrument's scores: the overall score and, for the TLX, each subscale."""
    if q.name == "tlx":
        out = {f"tlx_{i.id}": float(answers[i.id]) for i in q.items}
        out["raw_tlx"] = sum(answers[i.id] for i in q.items) / len(q.items)
        return out
    if q.name == "trust":
        vals = [(q.lo + q.hi - answers[i.id]) if i.reverse else answers[i.id] for i in q.items]
        return {"trust": sum(vals) / len(vals)}
    vals = [(q.hi - answers[i.id]) if i.reverse else (answers[i.id] - q.lo) for i in q.items]
    return {"sus": 2.5 * sum(vals)}


# -- demographics ------------------------------------------------------------------------------
DEMOGRAPHICS: dict[str, tuple[str, tuple[str, ...]]] = {
    "age_band": ("Age", ("18-24", "25-34", "35-44", "45-54", "55-64", "65+", "prefer not to say")),
    "gender": ("Gender", ("woman", "man", "non-binary", "another", "prefer not to say")),
    "robot_experience": ("Prior experience with robots",
                         ("none", "a little", "some", "a lot", "prefer not to say")),
    "vr_experience": ("Prior experience with VR or AR headsets",
                      ("none", "a little", "some", "a lot", "prefer not to say")),
}


def demographics_form() -> list[dict[str, Any]]:
    return [{"field": k, "label": lab, "options": list(opts)} for k, (lab, opts) in DEMOGRAPHICS.items()]


def check_demographics(args: dict[str, Any]) -> dict[str, str]:
    out = {}
    for k, (_, opts) in DEMOGRAPHICS.items():
        v = args.get(k)
        if v not in opts:
            raise InputError(f"demographics: {k} must be one of {', '.join(opts)}; got {v!r}")
        out[k] = v
    return out
