"""Rhubarb Lip Sync's mouth cues (JSON and TSV), for exchanging lip sync with other tools.

Rhubarb's JSON export::

    {"metadata": {"soundFile": "speech.wav", "duration": 1.23},
     "mouthCues": [{"start": 0.00, "end": 0.05, "value": "X"}, {"start": 0.05, "end": 0.27, "value": "D"}, ...]}

Cues are contiguous, in seconds with two decimals, values in ``A``-``H`` and ``X`` (idle). TSV is
one ``start<TAB>value`` line per cue (Rhubarb's ``tsv`` format). Here a cue list is three arrays:
start and end seconds and the shape letters.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import FormatError, naming

__all__ = ["MouthCues", "SHAPES", "read_rhubarb_json", "from_keys"]

SHAPES = "ABCDEFGHX"


@dataclass(eq=False)
class MouthCues:
    """Contiguous mouth cues: ``start``/``end`` seconds and one shape letter each."""

    start: NDArray[np.float64]
    end: NDArray[np.float64]
    values: list[str]
    sound_file: str = ""

    def __post_init__(self) -> None:
        self.start = np.asarray(self.start, np.float64).reshape(-1)
        self.end = np.asarray(self.end, np.float64).reshape(-1)
        if not (len(self.start) == len(self.end) == len(self.values)):
            raise FormatError("mouth cues: start, end and values differ in length")
        bad = [v for v in self.values if v not in SHAPES]
        if bad:
            raise FormatError(f"mouth cue shape {bad[0]!r}", expected="one of " + ", ".join(SHAPES))

    def __len__(self) -> int:
        return len(self.values)

    @property
    def duration(self) -> float:
        return float(self.end[-1]) if len(self.end) else 0.0

    def to_json(self) -> str:
        cues = [{"start": round(float(s), 2), "end": round(float(e), 2), "value": v} for s, e, v in zip(self.start, self.end, self.values)]
        return json.dumps({"metadata": {"soundFile": self.sound_file, "duration": round(self.duration, 2)}, "mouthCues": cues}, indent=2)

    def to_tsv(self) -> str:
        lines = [f"{s:.2f}\t{v}" for s, v in zip(self.start, self.values)]
        lines.append(f"{self.duration:.2f}\tX")
        return "\n".join(lines) + "\n"

    def shape_at(self, t: NDArray[np.float64]) -> list[str]:
        if not self.values:  # no cues: the mouth stays idle
            return ["X"] * int(np.size(t))
        i = np.clip(np.searchsorted(self.start, np.asarray(t, np.float64), side="right") - 1, 0, max(len(self) - 1, 0))
        return [self.values[k] for k in i]


def from_keys(start_ms: NDArray[np.integer], end_ms: NDArray[np.integer], shape_index: NDArray[np.integer], sound_file: str = "") -> MouthCues:
    """Cues from phoneme keys (ms) and their shape indices into :data:`SHAPES`; equal neighbours merge
    and keys under 10 ms (below Rhubarb's two-decimal resolution) join the previous cue."""
    s, e, v = [], [], []
    for a, b, k in zip(np.asarray(start_ms), np.asarray(end_ms), np.asarray(shape_index)):
        letter = SHAPES[int(k)]
        a_s, b_s = float(a) / 1000.0, float(b) / 1000.0
        if v and (v[-1] == letter or b_s - a_s < 0.01):
            e[-1] = max(e[-1], b_s)
            continue
        if e and a_s > e[-1]:  # a gap: idle
            s.append(e[-1]); e.append(a_s); v.append("X")  # noqa: E702
        s.append(a_s if not e else max(a_s, e[-1]))
        e.append(b_s)
        v.append(letter)
    return MouthCues(np.array(s), np.array(e), v, sound_file)


def read_rhubarb_json(path: str | PathLike[str]) -> MouthCues:
    p = Path(path)
    expected = '{"mouthCues": [{"start", "end", "value"}, ...]}'
    with naming(p):  # (MouthCues' own checks name no file)
        try:
            obj = json.loads(p.read_text(encoding="utf-8"))
            cues = obj["mouthCues"]
            meta = obj.get("metadata", {})
            if not isinstance(meta, dict):
                raise FormatError("Rhubarb JSON metadata is not an object", path=p, expected=expected)
            out = MouthCues(np.array([c["start"] for c in cues], float), np.array([c["end"] for c in cues], float),
                            [str(c["value"]) for c in cues], str(meta.get("soundFile", "")))
            for i, (s, e) in enumerate(zip(out.start, out.end)):
                if not (np.isfinite(s) and np.isfinite(e) and 0 <= s <= e) or (i and s < out.start[i - 1]):
                    raise FormatError(f"mouth cue {i} runs from {s} to {e} s", path=p,
                                      expected="finite times, start <= end, starts in ascending order")
            return out
        except FormatError:
            raise  # (ours already: kept out of the ValueError clause below)
        except OSError as exc:
            raise FormatError(f"cannot read: {exc.strerror or exc}", path=p) from None
        except (ValueError, KeyError, TypeError) as exc:
            raise FormatError(f"not Rhubarb JSON ({exc})", path=p, expected=expected) from None
