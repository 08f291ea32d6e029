"""DirectX .X files: read and write every encoding (text, binary, MSZIP-compressed; 32/64-bit floats).

Reading::

    from kinema.io import x
    xf = x.read("tiny.x")                 # or x.read(raw_bytes)
    xf.format, xf.float_size, xf.version  # "txt"|"bin"|"tzip"|"bzip", 32|64, (3, 2)|(3, 3)
    xf.declared_templates                 # names of the templates the file itself defines
    for obj, parent, depth, is_ref in xf.walk():   # depth-first, like the book's cXParser
        print("  " * depth, obj.template_name, obj.name, is_ref)

The object tree (:mod:`.objects`):

- :class:`XFile` -- ``.objects`` (top-level :class:`XObject` s in file order), ``.templates``
  (the :class:`TemplateRegistry` in effect: standard + registered + the file's own), ``.walk()``,
  ``.find(name, template=None)``, ``.find_all(template)``, ``.warnings`` (non-fatal issues such as
  restriction violations).
- :class:`XObject` -- ``.template`` (:class:`Template`), ``.template_name``, ``.guid`` (its
  template's ``uuid.UUID``), ``.name`` (``str`` or ``None``), ``.instance_guid``, ``.values``
  (member name -> value), ``obj[member]``, ``.children`` (:class:`XObject` or
  :class:`XReference`, file order), ``.objects(template=None)`` (children with references
  resolved), ``.first(template)``, ``.equals(other, rtol=, atol=)``, ``.packed(strings)`` (the
  member data in D3DX ``GetData`` layout, STRING as a 4-byte index into ``strings``).
- :class:`XReference` -- ``.name``, ``.instance_guid``, ``.target`` (the resolved
  :class:`XObject`), ``.guid``/``.template_name`` of the target.

Member values (:mod:`.values`): integers -> ``int``, FLOAT/DOUBLE -> ``float``, STRING -> ``str``,
a nested template -> ``dict``; numeric arrays -> NumPy arrays (``uint32`` DWORD, ``float32`` FLOAT
in 32-bit files, ``float64`` in 64-bit ones), string arrays -> ``list[str]``, arrays of templates
-> :class:`StructArray` (a sequence of dicts stored by column: ``mesh["vertices"].numeric()`` is
the ``(N, 3)`` array, ``mesh["faces"]["faceVertexIndices"]`` a :class:`Ragged` column).

Custom templates (the book's Path/Route, ContactEntry ...)::

    reg = x.TemplateRegistry.standard()
    reg.register('''xof 0303txt 0032
    template Path { <F8569BED-53B6-4923-AF0B-59A09271D556>
      DWORD Type; Vector Start; Vector Point1; Vector Point2; Vector End; }''')
    xf = x.read("route.x", templates=reg)          # files that declare them need no registry
    route = xf.find_all("Route")[0]
    route["Paths"]["Start"].numeric()              # (N, 3) starts; route["Paths"][0]["Type"]

Writing (:mod:`.writer`): ``x.write(objects_or_xfile, path_or_None, format="txt"|"bin"|"tzip"|
"bzip", float_size=32|64, templates=None)`` writes the templates the objects use (standard ones
only where the file declared them or they are custom) and returns the bytes when ``path`` is
``None``. Objects are built with ``XObject(template, name, values, children)``; values may be
given as the reader returns them, or as plain lists / ``(N, K)`` arrays for arrays of structs.

Errors: everything wrong with a file raises :class:`kinema.errors.XFileError` with the path,
line/column (text) or byte offset (binary; in the decompressed data for compressed files), and
what was expected / found.
"""

from ...errors import XFileError
from .header import Header
from .objects import XFile, XObject, XReference
from .reader import MAX_DEPTH, read
from .templates import Member, Template, TemplateRegistry
from .values import Ragged, StructArray, values_equal

__all__ = [
    "read",
    "write",
    "XFile",
    "XObject",
    "XReference",
    "Template",
    "Member",
    "TemplateRegistry",
    "StructArray",
    "Ragged",
    "Header",
    "XFileError",
    "values_equal",
    "MAX_DEPTH",
]


def write(*args, **kwargs):  # type: ignore[no-untyped-def]
    """See :func:`kinema.io.x.writer.write`."""
    from .writer import write as _write

    return _write(*args, **kwargs)
