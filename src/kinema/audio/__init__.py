"""Sound: decode any file FFmpeg reads (PyAV) and play it (sounddevice), GL-free.

The one-minute API::

    from kinema.audio import load_sound, play
    from kinema.timing import AudioClock

    sound = load_sound("waterfall.wav")          # Sound: samples (N, C) float32, rate
    playback = play(sound, loop=True)            # device if there is one, else a null sink
    clock = AudioClock(playback)                 # clock.now() == the audio position, seconds
    ...                                          # animate with clock.now()
    playback.pause(); playback.resume(); playback.seek(2.0); playback.close()

With no audio device (servers, CI) the null sink plays silently and its position advances with
real time, so code driven by the clock behaves the same. Several sounds placed in time (music, a looping engine, hits) become one track with
:func:`mix`; write it with :func:`write_wav` and return that path from ``Demo.audio_track()``.

The window uses a :class:`Timeline` (time follows the sound while it plays at
speed 1; pause and speed changes pause or move the sound). Offline rendering does not play at all:
it uses ``kinema.timing.FrameClock`` (frame ÷ fps) and ``kinema.render.video.VideoWriter(...,
audio=path)`` muxes the file into the video, both starting at t = 0.
"""

from .decode import Sound, load_sound, tone, write_wav
from .mix import mix, resample
from .playback import SINKS, Playback, device_available, play
from .timeline import Timeline

__all__ = ["Sound", "load_sound", "tone", "write_wav", "Playback", "play", "SINKS", "device_available", "Timeline", "mix", "resample"]
