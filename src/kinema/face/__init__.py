"""Facial animation (book ch. 11): phoneme tracks -> viseme weights, blinking, expressions, lip sync.

Facial animation is morphing with a schedule: everything here produces *weights* for a face mesh's
morph targets (:attr:`kinema.scene.Drawable.morph_weights`); the morph engine applies them.

- :mod:`.tables` -- Table 11.2 (IPA phonemes), the demo's codes and viseme meshes, Rhubarb shapes, ARPAbet.
- :mod:`.track` -- :class:`PhonemeTrack`: the book's ``FindPhoneme`` / ``GetAnimData``, batched over times.
- :mod:`.schedule` -- viseme weights: the book's cross-fade and a co-articulated (attack/release) schedule.
- :mod:`.idle` -- blinking (demo, book, jittered) and head motion.
- :mod:`.expressions` -- expression curves layered over speech.
- :mod:`.rig` -- :func:`face_mesh` (absolute targets -> deltas) and :class:`FaceRig` (all channels).
- :mod:`.lipsync` -- automatic lip sync from audio (pocketsphinx), optionally with a transcript.
"""

from .expressions import EMOTIONS, Expression, ExpressionLayer
from .idle import BlinkSchedule, HeadMotion, blink_book, blink_demo, yaw_pitch_roll
from .rig import FaceRig, face_mesh, viseme_targets
from .schedule import coarticulated_weights, crossfade_weights
from .track import AnimData, PhonemeTrack

__all__ = [
    "PhonemeTrack", "AnimData", "crossfade_weights", "coarticulated_weights", "blink_demo", "blink_book",
    "BlinkSchedule", "HeadMotion", "yaw_pitch_roll", "Expression", "ExpressionLayer", "EMOTIONS",
    "FaceRig", "face_mesh", "viseme_targets",
]
