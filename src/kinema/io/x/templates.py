"""Templates: the type system of .X files, and the registry of known templates.

A :class:`Template` has a name, a GUID, an ordered list of :class:`Member` s and a restriction
(``"closed"``: no children; ``"open"``: ``[...]``, any child; ``"restricted"``: only the listed
templates). A :class:`TemplateRegistry` maps names and GUIDs to templates. ``standard()`` gives a
registry with every standard template (spec Appendix A, DX9 ``rmxftmpl.x`` form, plus the
D3DX9 ``XSKINEXP``/``XEXTENSIONS`` templates: skinning, FVFData, DeclData, effects,
AnimTicksPerSecond, progressive meshes, patches). User code adds its own with
:meth:`TemplateRegistry.register` (the book's ``RegisterTemplates``).

Lookup rules (see docs/differences.md):

- data objects find their template by name, exactly first, then case-insensitively (Wine;
  this is how exporters' ``TextureFileName`` finds ``TextureFilename``);
- member types are matched exactly (``IndexColor`` is an error), except Wine's alias
  ``indexColor`` for ``IndexedColor``; primitive type keywords are case-insensitive;
- a later registration with the same name replaces the earlier one; a GUID maps to the most
  recently registered template with that GUID (the book's ClosedTemplate/ContactEntry share one);
- templates a file declares live in an overlay registry for that file only
  (:meth:`TemplateRegistry.child`), so a file's own ``Header``/``Frame`` wins inside that file.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Iterator, Union

import numpy as np

from .tokens import (
    CBRACE,
    CBRACKET,
    DOT,
    ELLIPSIS,
    GUID,
    INT,
    KEYWORD,
    NAME,
    OBRACE,
    OBRACKET,
    SEP_COMMA,
    SEP_NONE,
    SEP_SEMI,
    Tokens,
)

__all__ = ["Member", "Template", "TemplateRegistry", "PRIMITIVES", "STANDARD_TEMPLATES", "parse_guid_text", "guid_from_token"]

#: primitive keyword -> (NumPy dtype or "str"/"float", category): category 0 integer, 1 float, 2 string
PRIMITIVES: dict[str, tuple[str, int]] = {
    "WORD": ("<u2", 0),
    "DWORD": ("<u4", 0),
    "FLOAT": ("float", 1),
    "DOUBLE": ("<f8", 1),
    "CHAR": ("i1", 0),
    "UCHAR": ("u1", 0),
    "BYTE": ("u1", 0),
    "SWORD": ("<i2", 0),
    "SDWORD": ("<i4", 0),
    "STRING": ("str", 2),
    "CSTRING": ("str", 2),
    "UNICODE": ("str", 2),
    "LPSTR": ("str", 2),
}
#: integer ranges per primitive
INT_RANGES: dict[str, tuple[int, int]] = {
    "WORD": (0, 0xFFFF),
    "DWORD": (0, 0xFFFFFFFF),
    "CHAR": (-128, 127),
    "UCHAR": (0, 255),
    "BYTE": (0, 255),
    "SWORD": (-0x8000, 0x7FFF),
    "SDWORD": (-0x80000000, 0x7FFFFFFF),
}
#: the type written in files for each primitive (binary keyword names)
CANONICAL = {"BYTE": "UCHAR", "LPSTR": "STRING"}

#: member-type aliases Wine accepts (native d3dxof's own templates spell it this way)
TYPE_ALIASES = {"indexColor": "IndexedColor"}


def parse_guid_text(text: str) -> uuid.UUID:
    """``3D82AB43-62DA-11cf-AB39-0020AF71E433`` (spaces and braces allowed) -> UUID."""
    s = "".join(text.split()).strip("{}<>")
    return uuid.UUID(s)


def guid_from_token(tk: Tokens, t: int) -> uuid.UUID:
    if tk.binary:
        return uuid.UUID(bytes_le=tk.raw(t))
    try:
        return parse_guid_text(tk.text(t))
    except ValueError:
        raise tk.error("malformed GUID", t, expected="<XXXXXXXX-XXXX-XXXX-XXXX-XXXXXXXXXXXX>") from None


def guid_to_text(g: uuid.UUID) -> str:
    return str(g).upper()


@dataclass(frozen=True)
class Member:
    """One template member: ``type name`` or ``array type name[d1][d2]...``.

    ``dims`` is ``()`` for a scalar; each dimension is an ``int`` or the name of an earlier
    integer member of the same template.
    """

    name: str
    type: str
    dims: tuple[Union[int, str], ...] = ()
    is_array: bool = False

    @property
    def primitive(self) -> bool:
        return self.type in PRIMITIVES

    def declaration(self) -> str:
        dims = "".join(f"[{d}]" for d in self.dims)
        return f"{'array ' if self.is_array else ''}{self.type} {self.name}{dims};"


@dataclass(eq=False)
class Template:
    """A template definition. ``guid`` may be ``None`` (some old files omit it)."""

    name: str
    guid: uuid.UUID | None
    members: list[Member] = field(default_factory=list)
    restriction: str = "closed"  # "closed" | "open" | "restricted"
    allowed: list[tuple[str, uuid.UUID | None]] = field(default_factory=list)
    _cache: dict = field(default_factory=dict, repr=False)

    def __repr__(self) -> str:
        return f"Template({self.name!r}, {self.guid}, {len(self.members)} members, {self.restriction})"

    def member(self, name: str) -> Member:
        for m in self.members:
            if m.name == name:
                return m
        raise KeyError(f"template {self.name} has no member {name!r}")

    @property
    def is_open(self) -> bool:
        return self.restriction == "open"

    def allows(self, child: "Template") -> bool:
        """Whether an instance may hold a ``child`` object (restriction check)."""
        if self.restriction == "open":
            return True
        if self.restriction == "closed":
            return False
        lname = child.name.lower()
        for name, g in self.allowed:
            if name.lower() == lname or (g is not None and child.guid is not None and g == child.guid):
                return True
        return False

    def same_definition(self, other: "Template") -> bool:
        return (
            self.name == other.name
            and self.guid == other.guid
            and self.members == other.members
            and self.restriction == other.restriction
            and [(n, g) for n, g in self.allowed] == [(n, g) for n, g in other.allowed]
        )

    def text(self) -> str:
        """The template as .X text (what the writer emits)."""
        lines = [f"template {self.name} {{"]
        if self.guid is not None:
            lines.append(f" <{guid_to_text(self.guid)}>")
        for m in self.members:
            lines.append(" " + m.declaration())
        if self.restriction == "open":
            lines.append(" [...]")
        elif self.restriction == "restricted":
            parts = [f"{n} <{guid_to_text(g)}>" if g is not None else n for n, g in self.allowed]
            lines.append(" [" + ", ".join(parts) + "]")
        lines.append("}")
        return "\n".join(lines)


class TemplateRegistry:
    """Templates by name and GUID, optionally layered over a ``parent`` registry.

    ``registry["Mesh"]``, ``registry[uuid]``, ``registry.get(name_or_guid)``, ``name in registry``,
    iteration over template names. :meth:`register` accepts .X text or bytes (a header and
    template definitions, like ``RegisterTemplates``), a :class:`Template`, or a list of them.
    """

    def __init__(self, parent: "TemplateRegistry | None" = None) -> None:
        self.parent = parent
        self._by_name: dict[str, Template] = {}
        self._by_lower: dict[str, Template] = {}
        self._by_guid: dict[uuid.UUID, Template] = {}
        self._order: list[str] = []
        self.version = 0

    # ----- construction --------------------------------------------------------------------
    @classmethod
    def standard(cls) -> "TemplateRegistry":
        """A new registry holding every standard template and the book's own (yours to extend).

        The book's templates (:data:`BOOK_TEMPLATES`) sit in a layer of their own above the
        SDK's: they are known by name and GUID, but the writer still declares them in its output
        (other readers do not know them) and a file may redefine them freely.
        """
        reg = cls(parent=_book_base())
        return reg

    def child(self) -> "TemplateRegistry":
        """An overlay: templates registered there shadow this registry's, which stays unchanged."""
        return TemplateRegistry(parent=self)

    def copy(self) -> "TemplateRegistry":
        out = TemplateRegistry(parent=self.parent)
        for name in self._order:
            out.add(self._by_name[name])
        return out

    def add(self, template: Template) -> Template:
        """Register one template object (replacing one of the same name)."""
        if template.name in self._by_name:
            self._order.remove(template.name)
        self._by_name[template.name] = template
        self._by_lower[template.name.lower()] = template
        if template.guid is not None:
            self._by_guid[template.guid] = template
        self._order.append(template.name)
        self.version += 1
        return template

    def register(self, source: "str | bytes | Template | list[Template]") -> list[Template]:
        """Register templates; returns the ones added.

        ``source`` is .X text or bytes holding template definitions (with or without the
        ``xof`` header; any encoding), a :class:`Template`, or a list of templates.
        """
        if isinstance(source, Template):
            return [self.add(source)]
        if isinstance(source, list):
            return [self.add(t) for t in source]
        from .reader import read

        data = source.encode("utf-8") if isinstance(source, str) else bytes(source)
        if not data.startswith(b"xof "):
            data = b"xof 0303txt 0032\n" + data
        xf = read(data, templates=self)
        added = [xf.templates.local(name) for name in xf.declared_templates]
        if xf.objects:
            from ...errors import XFileError

            raise XFileError(
                f"template buffer holds data objects ({xf.objects[0].template_name}); RegisterTemplates takes templates only",
                expected="template definitions only",
            )
        return [self.add(t) for t in added if t is not None]

    # ----- lookup ----------------------------------------------------------------------------
    def local(self, name: str) -> Template | None:
        """A template registered in this layer itself (not a parent)."""
        return self._by_name.get(name)

    def get(self, key: "str | uuid.UUID", default: Template | None = None) -> Template | None:
        """By exact name, then case-insensitive name, or by GUID (``uuid.UUID`` or GUID text)."""
        if isinstance(key, uuid.UUID):
            return self.by_guid(key) or default
        t = self.exact(key)
        if t is None:
            t = self.by_name_nocase(key)
        if t is None and key.count("-") == 4:
            try:
                t = self.by_guid(parse_guid_text(key))
            except ValueError:
                t = None
        return t if t is not None else default

    def _chain(self, table: str, key: object) -> Template | None:
        """Look ``key`` up in this registry's ``table``, then in each parent's."""
        reg: TemplateRegistry | None = self
        while reg is not None:
            t = getattr(reg, table).get(key)
            if t is not None:
                return t
            reg = reg.parent
        return None

    def exact(self, name: str) -> Template | None:
        return self._chain("_by_name", name)

    def by_name_nocase(self, name: str) -> Template | None:
        return self._chain("_by_lower", name.lower())

    def by_guid(self, guid: uuid.UUID) -> Template | None:
        return self._chain("_by_guid", guid)

    def member_type(self, name: str) -> Template | None:
        """The template a member type name refers to (exact name, Wine's ``indexColor`` alias)."""
        t = self.exact(name)
        if t is None and name in TYPE_ALIASES:
            t = self.exact(TYPE_ALIASES[name])
        return t

    def __getitem__(self, key: "str | uuid.UUID") -> Template:
        t = self.get(key)
        if t is None:
            raise KeyError(f"no template {key!r}")
        return t

    def __contains__(self, key: object) -> bool:
        return isinstance(key, (str, uuid.UUID)) and self.get(key) is not None

    def names(self) -> list[str]:
        """All template names visible here (parents first, shadowed names once)."""
        out: list[str] = []
        seen: set[str] = set()
        chain = []
        reg: TemplateRegistry | None = self
        while reg is not None:
            chain.append(reg)
            reg = reg.parent
        for reg in reversed(chain):
            for n in reg._order:
                if n not in seen:
                    seen.add(n)
                    out.append(n)
        return out

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())

    def __repr__(self) -> str:
        return f"TemplateRegistry({len(self)} templates)"


# ----- parsing template definitions from tokens ---------------------------------------------------


def _word_upper(tk: Tokens, t: int) -> str | None:
    w = tk.word(t)
    return w.upper() if w is not None else None


def parse_template(tk: Tokens, t: int, registry: TemplateRegistry) -> tuple[Template, int]:
    """Parse ``template Name { <GUID> members [restriction] }`` starting at token ``t`` (the keyword)."""
    kind = tk.kind
    n = len(kind)

    def need(t: int, k: int, what: str) -> None:
        if t >= n or kind[t] != k:
            raise tk.error(f"bad template definition", t, expected=what)

    t += 1
    need(t, NAME, "the template's name")
    name = tk.text(t)
    t += 1
    need(t, OBRACE, "'{' after the template name")
    t += 1
    guid = None
    if t < n and kind[t] == GUID:
        guid = guid_from_token(tk, t)
        t += 1
    members: list[Member] = []
    restriction = "closed"
    allowed: list[tuple[str, uuid.UUID | None]] = []
    seen_names: dict[str, Member] = {}
    while True:
        if t >= n:
            raise tk.error(f"template {name}: unexpected end of file", t, expected="'}'")
        k = kind[t]
        if k == CBRACE:
            if tk.sep[t] != SEP_NONE:
                raise tk.error(f"template {name}: separator after '}}'", t, expected="a template or a data object")
            t += 1
            break
        if k == OBRACKET:
            # restriction group: [...] or [Name <GUID>, Name, ...]
            t += 1
            if t < n and kind[t] == ELLIPSIS:
                t += 1
                restriction = "open"
            elif t + 2 < n and kind[t] == DOT and kind[t + 1] == DOT and kind[t + 2] == DOT:
                t += 3
                restriction = "open"
            else:
                if restriction != "open":
                    restriction = "restricted"
                while True:
                    if t < n and kind[t] in (NAME, KEYWORD):
                        rname = tk.word(t) or ""
                        s = tk.sep[t]
                        t += 1
                        rg = None
                        if t < n and kind[t] == GUID and s == SEP_NONE:
                            rg = guid_from_token(tk, t)
                            s = tk.sep[t]
                            t += 1
                        if restriction != "open":
                            allowed.append((rname, rg))
                        if s == SEP_COMMA:
                            continue
                        if s != SEP_NONE:
                            raise tk.error(f"template {name}: bad separator in restriction list", t - 1, expected="',' or ']'")
                        continue
                    break
            need(t, CBRACKET, "']' closing the restriction list")
            t += 1
            continue
        # a member
        is_array = False
        w = _word_upper(tk, t)
        if w == "ARRAY":
            is_array = True
            t += 1
        if t >= n or kind[t] not in (NAME, KEYWORD):
            raise tk.error(f"template {name}: bad member", t, expected="a type name")
        tname = tk.word(t) or ""
        up = tname.upper()
        if up in PRIMITIVES:
            tname = CANONICAL.get(up, up)
        else:
            if up in ("BINARY", "BINARY_RESOURCE", "VOID"):
                raise tk.error(f"template {name}: member type {tname} is not supported", t)
            if registry.member_type(tname) is None:
                raise tk.error(f"template {name}: unknown member type '{tname}'", t, expected="a primitive type or a template defined earlier")
        if tk.sep[t] != SEP_NONE:
            raise tk.error(f"template {name}: separator after a member type", t, expected="the member's name")
        t += 1
        if t >= n or kind[t] != NAME:
            raise tk.error(f"template {name}: bad member", t, expected="a member name")
        mname = tk.text(t)
        msep = tk.sep[t]
        t += 1
        dims: list[int | str] = []
        if is_array:
            if msep != SEP_NONE:
                raise tk.error(f"template {name}: array member {mname} has no dimension", t - 1, expected="'['")
            while t < n and kind[t] == OBRACKET and msep == SEP_NONE:
                t += 1
                if t < n and kind[t] == INT:
                    v = float(tk.num[t])
                    if not 0 <= v <= 0xFFFFFFFF:
                        raise tk.error(f"template {name}: array size out of range", t, expected="0..4294967295")
                    dims.append(int(v))
                elif t < n and kind[t] == NAME:
                    ref = tk.text(t)
                    rm = seen_names.get(ref)
                    if rm is None or rm.dims or rm.type not in INT_RANGES:
                        raise tk.error(
                            f"template {name}: array size '{ref}' of {mname} is not an earlier integer member", t,
                            expected="an integer or the name of an earlier integer member",
                        )
                    dims.append(ref)
                else:
                    raise tk.error(f"template {name}: bad array size for {mname}", t, expected="an integer or a member name")
                t += 1
                need(t, CBRACKET, "']'")
                msep = tk.sep[t]
                t += 1
            if not dims:
                raise tk.error(f"template {name}: array member {mname} has no dimension", t, expected="'['")
        if msep != SEP_SEMI:
            raise tk.error(f"template {name}: member {mname} must end with ';'", t - 1, expected="';'")
        m = Member(mname, tname, tuple(dims), is_array)
        members.append(m)
        seen_names[mname] = m
    return Template(name, guid, members, restriction, allowed), t


# ----- the standard templates ---------------------------------------------------------------------

#: Standard templates (DX9 rmxftmpl.x, XSKINEXP_TEMPLATES, XEXTENSIONS_TEMPLATES and the D3DX9
#: effect/animation extras), GUIDs exactly as the SDK headers give them.
STANDARD_TEMPLATES = """xof 0303txt 0032
template Header { <3D82AB43-62DA-11CF-AB39-0020AF71E433> WORD major; WORD minor; DWORD flags; }
template Vector { <3D82AB5E-62DA-11CF-AB39-0020AF71E433> FLOAT x; FLOAT y; FLOAT z; }
template Coords2d { <F6F23F44-7686-11CF-8F52-0040333594A3> FLOAT u; FLOAT v; }
template Quaternion { <10DD46A3-775B-11CF-8F52-0040333594A3> FLOAT s; Vector v; }
template Matrix4x4 { <F6F23F45-7686-11CF-8F52-0040333594A3> array FLOAT matrix[16]; }
template ColorRGBA { <35FF44E0-6C7C-11CF-8F52-0040333594A3> FLOAT red; FLOAT green; FLOAT blue; FLOAT alpha; }
template ColorRGB { <D3E16E81-7835-11CF-8F52-0040333594A3> FLOAT red; FLOAT green; FLOAT blue; }
template IndexedColor { <1630B820-7842-11CF-8F52-0040333594A3> DWORD index; ColorRGBA indexColor; }
template Boolean { <4885AE61-78E8-11CF-8F52-0040333594A3> WORD truefalse; }
template Boolean2d { <4885AE63-78E8-11CF-8F52-0040333594A3> Boolean u; Boolean v; }
template MaterialWrap { <4885AE60-78E8-11CF-8F52-0040333594A3> Boolean u; Boolean v; }
template TextureFilename { <A42790E1-7810-11CF-8F52-0040333594A3> STRING filename; }
template Material { <3D82AB4D-62DA-11CF-AB39-0020AF71E433>
  ColorRGBA faceColor; FLOAT power; ColorRGB specularColor; ColorRGB emissiveColor; [...] }
template MeshFace { <3D82AB5F-62DA-11CF-AB39-0020AF71E433>
  DWORD nFaceVertexIndices; array DWORD faceVertexIndices[nFaceVertexIndices]; }
template MeshFaceWraps { <4885AE62-78E8-11CF-8F52-0040333594A3> DWORD nFaceWrapValues; Boolean2d faceWrapValues; }
template MeshTextureCoords { <F6F23F40-7686-11CF-8F52-0040333594A3>
  DWORD nTextureCoords; array Coords2d textureCoords[nTextureCoords]; }
template MeshMaterialList { <F6F23F42-7686-11CF-8F52-0040333594A3>
  DWORD nMaterials; DWORD nFaceIndexes; array DWORD faceIndexes[nFaceIndexes]; [Material <3D82AB4D-62DA-11CF-AB39-0020AF71E433>] }
template MeshNormals { <F6F23F43-7686-11CF-8F52-0040333594A3>
  DWORD nNormals; array Vector normals[nNormals]; DWORD nFaceNormals; array MeshFace faceNormals[nFaceNormals]; }
template MeshVertexColors { <1630B821-7842-11CF-8F52-0040333594A3>
  DWORD nVertexColors; array IndexedColor vertexColors[nVertexColors]; }
template Mesh { <3D82AB44-62DA-11CF-AB39-0020AF71E433>
  DWORD nVertices; array Vector vertices[nVertices]; DWORD nFaces; array MeshFace faces[nFaces]; [...] }
template FrameTransformMatrix { <F6F23F41-7686-11CF-8F52-0040333594A3> Matrix4x4 frameMatrix; }
template Frame { <3D82AB46-62DA-11CF-AB39-0020AF71E433> [...] }
template FloatKeys { <10DD46A9-775B-11CF-8F52-0040333594A3> DWORD nValues; array FLOAT values[nValues]; }
template TimedFloatKeys { <F406B180-7B3B-11CF-8F52-0040333594A3> DWORD time; FloatKeys tfkeys; }
template AnimationKey { <10DD46A8-775B-11CF-8F52-0040333594A3>
  DWORD keyType; DWORD nKeys; array TimedFloatKeys keys[nKeys]; }
template AnimationOptions { <E2BF56C0-840F-11CF-8F52-0040333594A3> DWORD openclosed; DWORD positionquality; }
template Animation { <3D82AB4F-62DA-11CF-AB39-0020AF71E433> [...] }
template AnimationSet { <3D82AB50-62DA-11CF-AB39-0020AF71E433> [Animation <3D82AB4F-62DA-11CF-AB39-0020AF71E433>] }
template Url { <3A23EEA1-94B1-11D0-AB39-0020AF71E433> DWORD nUrls; array STRING urls[nUrls]; }
template ProgressiveMesh { <8A63C360-997D-11D0-941C-0080C80CFA7B> [Url, InlineData] }
template Guid { <A42790E0-7810-11CF-8F52-0040333594A3> DWORD data1; WORD data2; WORD data3; array UCHAR data4[8]; }
template StringProperty { <7F0F21E0-BFE1-11D1-82C0-00A0C9697271> STRING key; STRING value; }
template PropertyBag { <7F0F21E1-BFE1-11D1-82C0-00A0C9697271> [StringProperty <7F0F21E0-BFE1-11D1-82C0-00A0C9697271>] }
template ExternalVisual { <98116AA0-BDBA-11D1-82C0-00A0C9697271> Guid guidExternalVisual; [...] }
template RightHanded { <7F5D5EA0-D53A-11D1-82C0-00A0C9697271> DWORD bRightHanded; }
template XSkinMeshHeader { <3CF169CE-FF7C-44AB-93C0-F78F62D172E2>
  WORD nMaxSkinWeightsPerVertex; WORD nMaxSkinWeightsPerFace; WORD nBones; }
template VertexDuplicationIndices { <B8D65549-D7C9-4995-89CF-53A9A8B031E3>
  DWORD nIndices; DWORD nOriginalVertices; array DWORD indices[nIndices]; }
template FaceAdjacency { <A64C844A-E282-4756-8B80-250CDE04398C> DWORD nIndices; array DWORD indices[nIndices]; }
template SkinWeights { <6F0D123B-BAD2-4167-A0D0-80224F25FABB>
  STRING transformNodeName; DWORD nWeights; array DWORD vertexIndices[nWeights]; array FLOAT weights[nWeights];
  Matrix4x4 matrixOffset; }
template Patch { <A3EB5D44-FC22-429D-9AFB-3221CB9719A6> DWORD nControlIndices; array DWORD controlIndices[nControlIndices]; }
template PatchMesh { <D02C95CC-EDBA-4305-9B5D-1820D7704BBF>
  DWORD nVertices; array Vector vertices[nVertices]; DWORD nPatches; array Patch patches[nPatches]; [...] }
template PatchMesh9 { <B9EC94E1-B9A6-4251-BA18-94893F02C0EA>
  DWORD Type; DWORD Degree; DWORD Basis; DWORD nVertices; array Vector vertices[nVertices];
  DWORD nPatches; array Patch patches[nPatches]; [...] }
template FVFData { <B6E70A0E-8EF9-4E83-94AD-ECC8B0C04897> DWORD dwFVF; DWORD nDWords; array DWORD data[nDWords]; }
template VertexElement { <F752461C-1E23-48F6-B9F8-8350850F336F> DWORD Type; DWORD Method; DWORD Usage; DWORD UsageIndex; }
template DeclData { <BF22E553-292C-4781-9FEA-62BD554BDD93>
  DWORD nElements; array VertexElement Elements[nElements]; DWORD nDWords; array DWORD data[nDWords]; }
template PMAttributeRange { <917E0427-C61E-4A14-9C64-AFE65F9E9844>
  DWORD iFaceOffset; DWORD nFacesMin; DWORD nFacesMax; DWORD iVertexOffset; DWORD nVerticesMin; DWORD nVerticesMax; }
template PMVSplitRecord { <574CCC14-F0B3-4333-822D-93E8A8A08E4C> DWORD iFaceCLW; DWORD iVlrOffset; DWORD iCode; }
template PMInfo { <B6C3E656-EC8B-4B92-9B62-681659522947>
  DWORD nAttributes; array PMAttributeRange attributeRanges[nAttributes]; DWORD nMaxValence;
  DWORD nMinLogicalVertices; DWORD nMaxLogicalVertices; DWORD nVSplits; array PMVSplitRecord splitRecords[nVSplits];
  DWORD nAttributeMispredicts; array DWORD attributeMispredicts[nAttributeMispredicts]; }
template EffectFloats { <F1CFE2B3-0DE3-4E28-AFA1-155A750A282D> DWORD nFloats; array FLOAT Floats[nFloats]; }
template EffectString { <D55B097E-BDB6-4C52-B03D-6051C89D0E42> STRING Value; }
template EffectDWord { <622C0ED0-956E-4DA9-908A-2AF94F3CE716> DWORD Value; }
template EffectParamFloats { <3014B9A0-62F5-478C-9B86-E4AC9F4E418B> STRING ParamName; DWORD nFloats; array FLOAT Floats[nFloats]; }
template EffectParamString { <1DBC4C88-94C1-46EE-9076-2C28818C9481> STRING ParamName; STRING Value; }
template EffectParamDWord { <E13963BC-AE51-4C5D-B00F-CFA3A9D97CE5> STRING ParamName; DWORD Value; }
template EffectInstance { <E331F7E4-0559-4CC2-8E99-1CEC1657928F> STRING EffectFilename; [...] }
template AnimTicksPerSecond { <9E415A43-7BA6-4A73-8743-B73D47E88476> DWORD AnimTicksPerSecond; }
template CompressedAnimationSet { <7F9B00B3-F125-4890-876E-1C42BF697C4D>
  DWORD CompressedBlockSize; FLOAT TicksPerSec; DWORD PlaybackType; DWORD BufferLength; array DWORD CompressedData[BufferLength]; }
"""


#: The book's own templates (morphing ch. 9, phonemes ch. 11, cloth ch. 13), GUIDs exactly as the
#: book's ``DEFINE_GUID``s give them. Files on the CD declare them (one ch. 9 tool adds a
#: ``DWORD Loop`` to MorphAnimationSet under the same GUID); a file's own declaration wins.
BOOK_TEMPLATES = """xof 0303txt 0032
template MorphAnimationKey { <2746B58A-B375-4cc3-8D23-7D094D3C7C67> DWORD Time; STRING MeshName; }
template MorphAnimationSet { <0892DE81-915A-4f34-B503-F7C397CB9E06> DWORD NumKeys; array MorphAnimationKey Keys[NumKeys]; }
template Phoneme { <12B0FB22-4F25-4adb-BA00-E5B9C18A839D> DWORD PhonemeIndex; DWORD StartTime; DWORD EndTime; }
template PhonemeSequence { <918DEE50-657C-48b0-94A5-15EC23E63BC9> DWORD NumPhonemes; array Phoneme Phonemes[NumPhonemes]; }
template ClothMasses { <F5AD0F93-9BF2-4bcf-B7CF-D68CD6B54156> DWORD NumPoints; array FLOAT Mass[NumPoints]; }
template ClothSprings { <8C08B088-728E-46c8-BE87-72672B81DB11> DWORD NumSprings; DWORD NumVertices; array DWORD Vertex[NumVertices]; }
"""


def _frozen_layer(text: str, label: str, parent: TemplateRegistry | None) -> TemplateRegistry:
    """A registry layer holding the templates declared in ``text`` (shared, so frozen at version 0)."""
    from .lexer import tokenize_text

    reg = TemplateRegistry(parent=parent)
    tk = tokenize_text(text.encode("ascii"), label)
    t = 0
    while t < len(tk):
        tmpl, t = parse_template(tk, t, reg)
        reg.add(tmpl)
    # freeze: the base is shared; user registrations go to child layers
    reg.version = 0
    return reg


@lru_cache(maxsize=1)
def _book_base() -> TemplateRegistry:
    return _frozen_layer(BOOK_TEMPLATES, "<book templates>", _standard_base())


def book_names() -> list[str]:
    """Names of the book's own templates (morphing, phonemes, cloth)."""
    return [n for n in _book_base()._order]


@lru_cache(maxsize=1)
def _standard_base() -> TemplateRegistry:
    return _frozen_layer(STANDARD_TEMPLATES, "<standard templates>", None)


def standard_names() -> list[str]:
    return _standard_base().names()


def np_dtype(prim: str, float_size: int) -> np.dtype:
    spec = PRIMITIVES[prim][0]
    if spec == "float":
        return np.dtype("<f4" if float_size == 32 else "<f8")
    return np.dtype(spec)
