"""The object tree of an .X file: :class:`XFile`, :class:`XObject`, :class:`XReference`."""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Union

from ...errors import XFileError
from .templates import Template, TemplateRegistry
from .values import values_equal

__all__ = ["XObject", "XReference", "XFile", "Child"]


class XObject:
    """One data object: an instance of :attr:`template`, with member :attr:`values` and children.

    ``obj["nVertices"]`` reads a member; ``obj.children`` holds child objects and
    :class:`XReference` s in file order. ``name`` is ``None`` for an unnamed object;
    ``instance_guid`` the optional GUID after its ``{``. ``offset`` is where it starts in the
    (decompressed) file, for messages.
    """

    __slots__ = ("template", "name", "values", "children", "instance_guid", "offset")

    def __init__(
        self,
        template: Template,
        name: str | None = None,
        values: dict[str, Any] | None = None,
        children: "list[Child] | None" = None,
        instance_guid: uuid.UUID | None = None,
        offset: int | None = None,
    ) -> None:
        self.template = template
        self.name = name
        self.values = values if values is not None else {}
        self.children = children if children is not None else []
        self.instance_guid = instance_guid
        self.offset = offset

    @property
    def template_name(self) -> str:
        return self.template.name

    @property
    def guid(self) -> uuid.UUID | None:
        """GUID of the object's template (what the book's ``GetObjectGUID`` returns)."""
        return self.template.guid

    @property
    def is_reference(self) -> bool:
        return False

    def __getitem__(self, member: str) -> Any:
        try:
            return self.values[member]
        except KeyError:
            raise KeyError(f"{self.template.name} has no member {member!r} (members: {', '.join(self.values)})") from None

    def get(self, member: str, default: Any = None) -> Any:
        return self.values.get(member, default)

    def __contains__(self, member: str) -> bool:
        return member in self.values

    def objects(self, template: str | uuid.UUID | None = None, *, references: bool = True) -> list["XObject"]:
        """Child objects (references resolved when ``references``), optionally of one template (name or GUID)."""
        out = []
        for c in self.children:
            obj = c.target if isinstance(c, XReference) else c
            if isinstance(c, XReference) and not references:
                continue
            if obj is None:
                continue
            if template is None or _matches(obj.template, template):
                out.append(obj)
        return out

    def first(self, template: str | uuid.UUID) -> "XObject | None":
        found = self.objects(template)
        return found[0] if found else None

    def packed(self, strings: list[str] | None = None, registry: "TemplateRegistry | None" = None) -> bytes:
        """The member data as D3DX's ``GetData`` lays it out: little-endian, no padding, nested
        templates inlined, arrays contiguous, FLOAT 4 bytes, DOUBLE 8. A STRING is a 4-byte index
        into ``strings`` (appended to; pass a list to collect them) instead of a pointer (spec §6.11).
        """
        from .values import pack_values

        out = bytearray()
        pack_values(self.template, self.values, out, [] if strings is None else strings, registry or self.template._cache.get("registry") or TemplateRegistry.standard())
        return bytes(out)

    def equals(self, other: object, rtol: float = 0.0, atol: float = 0.0) -> bool:
        """Same template name, object name, values (floats within tolerance) and children."""
        if not isinstance(other, XObject):
            return False
        if self.template.name != other.template.name or self.name != other.name or self.template.guid != other.template.guid:
            return False
        if self.instance_guid != other.instance_guid:
            return False
        if self.values.keys() != other.values.keys():
            return False
        if not all(values_equal(self.values[k], other.values[k], rtol, atol) for k in self.values):
            return False
        if len(self.children) != len(other.children):
            return False
        for a, b in zip(self.children, other.children):
            if isinstance(a, XReference) or isinstance(b, XReference):
                if not (isinstance(a, XReference) and isinstance(b, XReference)) or a.name != b.name or a.instance_guid != b.instance_guid:
                    return False
            elif not a.equals(b, rtol, atol):
                return False
        return True

    def __eq__(self, other: object) -> bool:
        return self.equals(other)

    __hash__ = object.__hash__

    def __repr__(self) -> str:
        name = f" {self.name}" if self.name else ""
        return f"<XObject {self.template.name}{name}: {len(self.values)} members, {len(self.children)} children>"


class XReference:
    """A data reference ``{ Name }`` / ``{ Name <GUID> }`` / ``{ <GUID> }`` and the object it resolves to."""

    __slots__ = ("name", "instance_guid", "target", "offset")

    def __init__(self, name: str | None, instance_guid: uuid.UUID | None = None, target: XObject | None = None, offset: int | None = None) -> None:
        self.name = name
        self.instance_guid = instance_guid
        self.target = target
        self.offset = offset

    @property
    def is_reference(self) -> bool:
        return True

    @property
    def guid(self) -> uuid.UUID | None:
        """GUID of the referenced object's template (``GetObjectGUID`` after ``Resolve``)."""
        return self.target.template.guid if self.target is not None else None

    @property
    def template(self) -> Template | None:
        return self.target.template if self.target is not None else None

    @property
    def template_name(self) -> str | None:
        return self.target.template.name if self.target is not None else None

    def __repr__(self) -> str:
        tgt = f" -> {self.target.template.name}" if self.target is not None else " (unresolved)"
        return f"<XReference {{{self.name or self.instance_guid}}}{tgt}>"


Child = Union[XObject, XReference]


def _matches(t: Template, key: str | uuid.UUID) -> bool:
    if isinstance(key, uuid.UUID):
        return t.guid == key
    return t.name == key or t.name.lower() == key.lower()


@dataclass(eq=False)
class XFile:
    """A parsed .X file: header facts, the templates in effect, and the top-level objects."""

    format: str = "txt"
    float_size: int = 32
    version: tuple[int, int] = (3, 3)
    templates: TemplateRegistry = field(default_factory=TemplateRegistry.standard)
    declared_templates: list[str] = field(default_factory=list)
    objects: list[XObject] = field(default_factory=list)
    path: Path | None = None
    warnings: list[str] = field(default_factory=list)
    data: bytes | None = field(default=None, repr=False)

    def error(self, message: str, where: "XObject | XReference | int | None" = None, *, expected: str | None = None, found: str | None = None) -> "XFileError":
        """An :class:`XFileError` located at an object (line/column or offset in this file)."""
        from .tokens import located_error

        offset = where.offset if isinstance(where, (XObject, XReference)) else where
        if offset is None or self.data is None:
            from ...errors import XFileError

            return XFileError(message, path=self.path, expected=expected, found=found)
        return located_error(
            self.data, int(offset), message, path=self.path, binary=self.format in ("bin", "bzip"),
            compressed=self.format in ("tzip", "bzip"), expected=expected, found=found,
        )

    def walk(self, *, references: bool = True) -> Iterator[tuple[XObject, XObject | None, int, bool]]:
        """Depth-first ``(object, parent, depth, is_reference)``, like the book's cXParser.

        A reference is visited as its target with ``is_reference=True``, and so are the target's
        children (the book's ForceReference); a reference back into its own ancestry is
        reported but not descended into again. ``references=False`` skips references.
        """
        stack: list[tuple[XObject, XObject | None, int, bool]] = [(o, None, 0, False) for o in reversed(self.objects)]
        # the chain of objects above the current one (ids), to guard reference cycles
        active: list[tuple[int, int]] = []
        on_path: set[int] = set()
        while stack:
            obj, parent, depth, ref = stack.pop()
            while active and active[-1][0] >= depth:
                on_path.discard(active.pop()[1])
            yield obj, parent, depth, ref
            oid = id(obj)
            if oid in on_path:
                continue
            if obj.children:
                active.append((depth, oid))
                on_path.add(oid)
            for c in reversed(obj.children):
                if isinstance(c, XReference):
                    if not references or c.target is None:
                        continue
                    stack.append((c.target, obj, depth + 1, True))
                else:
                    stack.append((c, obj, depth + 1, ref))

    def find_all(self, template: str | uuid.UUID, *, references: bool = False) -> list[XObject]:
        """Every object of a template (by name or GUID), depth-first."""
        return [o for o, _, _, r in self.walk(references=references) if _matches(o.template, template) and (references or not r)]

    def find(self, name: str, template: str | uuid.UUID | None = None) -> XObject | None:
        """The first object called ``name`` (optionally of ``template``)."""
        for o, _, _, r in self.walk(references=False):
            if o.name == name and (template is None or _matches(o.template, template)):
                return o
        return None

    def equals(self, other: "XFile", rtol: float = 0.0, atol: float = 0.0) -> bool:
        return len(self.objects) == len(other.objects) and all(a.equals(b, rtol, atol) for a, b in zip(self.objects, other.objects))

    def __repr__(self) -> str:
        return (
            f"<XFile {self.path.name if self.path else ''} {self.format}/{self.float_size} v{self.version[0]}.{self.version[1]}: "
            f"{len(self.objects)} top-level objects, {len(self.declared_templates)} declared templates>"
        )
