"""The time a player shows: it follows the sound while the sound plays, else advances by frames.

:class:`Timeline` is what the window uses. With a :class:`~kinema.audio.Playback` attached and
playing at speed 1, ``tick()`` returns the audio position (``AudioClock``): picture follows sound.
Paused, it holds (and pauses the sound); at another speed the sound is paused and time advances
by ``dt × speed``; back at speed 1 the sound is moved to the current time and resumes. After a
sound that does not loop has ended, time goes on by frames.
"""

from __future__ import annotations

from .playback import Playback

__all__ = ["Timeline"]


class Timeline:
    """Play/pause/speed/seek for a player, driven by ``tick(dt)`` once per frame."""

    def __init__(self, playback: Playback | None = None, *, start: float = 0.0) -> None:
        self.playback = playback
        self.t = float(start)
        self.playing = True
        self.speed = 1.0
        if playback is not None:
            playback.seek(self.t)
            playback.resume()

    @property
    def follows_audio(self) -> bool:
        return self.playback is not None and self.playing and self.speed == 1.0

    def tick(self, dt: float) -> float:
        """The time for this frame (``dt``: seconds since the last frame, used without sound)."""
        if self.follows_audio:
            assert self.playback is not None
            pos = self.playback.position()
            # after a sound that does not loop has ended, frame time goes on from its end
            self.t = max(self.t + max(0.0, float(dt)), pos) if self.playback.finished else pos
        elif self.playing:
            self.t += max(0.0, float(dt)) * self.speed
        return self.t

    def _sync_sound(self) -> None:
        if self.playback is None:
            return
        if self.follows_audio:
            self.playback.seek(self.t)
            self.playback.resume()
        else:
            self.playback.pause()

    def set_playing(self, playing: bool) -> None:
        self.playing = bool(playing)
        self._sync_sound()

    def toggle(self) -> bool:
        """Play <-> pause; returns whether it now plays."""
        self.set_playing(not self.playing)
        return self.playing

    def set_speed(self, speed: float) -> None:
        self.speed = float(speed)
        self._sync_sound()

    def seek(self, t: float) -> None:
        self.t = max(0.0, float(t))
        if self.playback is not None:
            self.playback.seek(self.t)

    def close(self) -> None:
        if self.playback is not None:
            self.playback.close()
