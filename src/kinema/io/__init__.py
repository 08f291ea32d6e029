"""File formats, below the scene layer: parsers and writers that know bytes, not scenes.

- :mod:`kinema.io.x` -- DirectX .X files (text, binary, MSZIP-compressed; read and write).

Modules here import nothing from :mod:`kinema.scene`; the scene builders
(``kinema.scene.from_x`` ...) turn what they return into :class:`kinema.scene.Scene` objects.
"""
