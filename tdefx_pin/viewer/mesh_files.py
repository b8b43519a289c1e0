"""Mesh files for display, confined to the robot's own folders.

The viewer puts what it reads into the HTML page and into the live server's scene (meshes as
they are, textures as base64), so a robot folder whose URDF or meshes name other local files
(``../../../../etc/passwd`` as a texture, an absolute path, a symlink) would copy those files
into a page that is then shared. Every file read for display is checked here first:

- The *robot's tree* is the URDF's folder, or the nearest folder above it that holds a
  ``package.xml`` (the URDF's ROS package; the home folder and ``/`` are never one). A
  ``package://NAME/...`` mesh may also come from the tree of package NAME: a folder NAME that
  holds a ``package.xml`` or lies in a ``ROS_PACKAGE_PATH`` entry (or ``AMENT_PREFIX_PATH``'s
  ``share``).
- A file is inside a tree when its real path (every symlink followed) is under the tree's real
  path. A mesh outside is dropped; a texture, material or image outside is dropped and the mesh
  is drawn without it; each drop is one line of the caller's single warning.
- Only formats whose references are checked here are shown: STL, PLY and OFF (they name no
  other file), OBJ (``mtllib``; ``map_*`` and the other maps of its .mtl files), COLLADA
  (``<image>`` ``init_from``/``ref``), glTF and GLB (``buffers`` and ``images`` URIs).

What passes is copied into a private folder under neutral names, and Pinocchio, coal/assimp
and meshcat read only those copies: no file is opened after its check, and no local path ends
up in the page. What the copies leave out is never shown anyway: meshcat 0.3.2 gets no OBJ
materials and draws glTF as triangles (both in the URDF's colour), so OBJ files lose their
``mtllib``/``maplib``/``call``/``csh`` lines and glTF images become a blank pixel.
"""

from __future__ import annotations

import base64
import json
import mimetypes
import os
import re
import stat
import struct
import xml.etree.ElementTree as ET
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlsplit

from ..urdf_check import MAX_MESH_BYTES, describe_file_kind

__all__ = ["MESH_FORMATS", "MeshCopies", "RefusedFileError", "Trees", "read_display_file"]

#: Mesh file suffixes the viewer shows (compared in lower case).
MESH_FORMATS = (".dae", ".glb", ".gltf", ".obj", ".off", ".ply", ".stl")

_COLLADA_14 = "{http://www.collada.org/2005/11/COLLADASchema}"
_OBJ_DROPPED = (b"mtllib", b"maplib", b"call", b"csh")
_MTL_MAPS = ("bump", "disp", "decal", "refl", "norm")
_GLB_MAGIC, _GLB_JSON, _GLB_BIN = b"glTF", 0x4E4F534A, 0x004E4942
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


class RefusedFileError(Exception):
    """A file that may not be read for display; ``str()`` says why, e.g. ``outside ...``."""


def _blank_png() -> bytes:
    """A 1x1 white PNG: what a dropped texture is replaced by."""

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = struct.pack(">I", zlib.crc32(kind + body))
        return struct.pack(">I", len(body)) + kind + body + crc

    header = struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0)
    pixels = chunk(b"IDAT", zlib.compress(b"\x00\xff\xff\xff"))
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + pixels + chunk(b"IEND", b"")


BLANK_PNG = _blank_png()
BLANK_PNG_URI = "data:image/png;base64," + base64.b64encode(BLANK_PNG).decode("ascii")


def _real(path: Path | str) -> Path:
    return Path(os.path.realpath(path))


def _outside(real: Path, roots: tuple[Path, ...]) -> str | None:
    """Why ``real`` may not be read (not under a root, or in a hidden folder below it)."""
    for root in roots:
        if real.is_relative_to(root):
            if any(part.startswith(".") for part in real.relative_to(root).parts):
                return f"in a hidden folder of {root}"
            return None
    return f"outside {' and '.join(str(r) for r in roots)}"


def _robot_tree(urdf: Path) -> Path:
    """The URDF's folder, or its nearest ancestor holding a package.xml (not home, not /)."""
    here = _real(urdf.parent)
    home = _real(Path.home())
    for folder in (here, *here.parents):
        if folder == folder.parent or folder == home:
            break
        if (folder / "package.xml").is_file():
            return folder
    return here


@dataclass(frozen=True)
class Trees:
    """Where the meshes of one URDF may come from.

    Attributes:
        urdf_dir: The URDF's folder as given (relative mesh names start there).
        robot: Real path of the robot's tree.
        package_dirs: Folders searched for ``package://NAME`` (the URDF's ancestors, then
            ``ROS_PACKAGE_PATH`` and ``AMENT_PREFIX_PATH``/share), each with whether it came
            from those (the user's own package paths).
    """

    urdf_dir: Path
    robot: Path
    package_dirs: tuple[tuple[Path, bool], ...]

    @classmethod
    def of(cls, urdf: Path) -> Trees:
        """The trees of the URDF file ``urdf``."""
        ancestors = [(p, False) for p in _real(urdf).parents]
        ros = [Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
        ament = os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
        ros += [Path(d) / "share" for d in ament if d]  # ROS 2, as Pinocchio searches
        dirs = tuple(ancestors + [(d, True) for d in ros])
        return cls(Path(urdf).parent, _robot_tree(Path(urdf)), dirs)

    def locate(self, filename: str) -> tuple[Path, tuple[Path, ...]]:
        """The path of a URDF mesh ``filename`` and the trees its own references may come from.

        Raises:
            RefusedFileError: It does not exist (``not found``), is no regular file (``not a
                regular file: a FIFO (named pipe)``), or lies outside the trees.
        """
        if filename.startswith("package://"):
            return self._locate_package(filename[len("package://") :])
        path = Path(_uri_path(filename))
        path = path if path.is_absolute() else self.urdf_dir / path
        if not path.is_file():
            raise RefusedFileError(_absent(path))
        why = _outside(_real(path), (self.robot,))
        if why:
            raise RefusedFileError(f"{why}, the robot's folder")
        return path, (self.robot,)

    def _locate_package(self, rest: str) -> tuple[Path, tuple[Path, ...]]:
        name, _, sub = rest.partition("/")
        if name in ("", ".", "..") or not sub:
            raise RefusedFileError("not a package://NAME/PATH file name")
        outside, other = False, None
        for folder, from_ros in self.package_dirs:
            path = folder / name / sub
            if not path.is_file():
                other = other or (None if _absent(path) == "not found" else _absent(path))
                continue
            package = _real(folder / name)
            is_package = from_ros or (package / "package.xml").is_file()
            roots = (package, self.robot) if is_package else (self.robot,)
            if _outside(_real(path), roots) is None:
                return path, roots
            outside = True
        if outside:
            raise RefusedFileError(
                f"outside package {name!r} and the robot's folder {self.robot} (a package is a "
                "folder holding package.xml, or one in ROS_PACKAGE_PATH)"
            )
        raise RefusedFileError(other or "not found")


def _absent(path: Path) -> str:
    """Why ``path``, no regular file, is not read: ``not found``, or what it is instead."""
    kind = describe_file_kind(path)
    return "not found" if kind == "missing" else f"not a regular file: {kind}"


def _uri_path(text: str) -> str:
    """The local path a file name or ``file://`` URI names.

    Raises:
        RefusedFileError: It is a URL of another scheme (http:, data:, ...) or of another host.
    """
    if text.startswith("file://"):
        parts = urlsplit(text)
        if parts.netloc not in ("", "localhost"):
            raise RefusedFileError(f"a file on another host ({parts.netloc})")
        return unquote(parts.path)
    if _SCHEME.match(text):
        raise RefusedFileError("a URL, not a local file")
    return text


def reference(text: str, base: Path, roots: tuple[Path, ...]) -> Path:
    """The real path of a file a mesh refers to (``text``, relative to the mesh's folder).

    Raises:
        RefusedFileError: It is not a local file, does not exist, or lies outside ``roots``.
    """
    raw = _uri_path(text.strip())
    path = Path(raw) if Path(raw).is_absolute() else base / raw
    if not path.is_file() and "%" in raw:  # a URI-encoded relative name (COLLADA, glTF)
        decoded = Path(unquote(raw))
        path = decoded if decoded.is_absolute() else base / decoded
    if not path.is_file():
        raise RefusedFileError(_absent(path))
    real = _real(path)
    why = _outside(real, roots)
    if why:
        raise RefusedFileError(why)
    return real


def read_display_file(path: Path, limit: int = MAX_MESH_BYTES) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them (as URDFs are bounded).

    The size is checked before the file is opened, and again while reading (never more than
    ``limit + 1`` bytes are read, so a file growing, or a FIFO or device swapped in, cannot
    exhaust memory or block).

    Raises:
        RefusedFileError: Not a regular file, unreadable, or larger than ``limit`` (naming its
            size and the limit).
    """
    try:
        size = os.stat(path).st_size
        if size > limit:
            raise RefusedFileError(_too_large(size, limit))
        with os.fdopen(os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0)), "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise RefusedFileError("unreadable: not a regular file")
            data = f.read(limit + 1)
    except OSError as exc:
        raise RefusedFileError(f"unreadable: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise RefusedFileError(_too_large(len(data), limit))
    return data


def _too_large(size: int, limit: int) -> str:
    return (f"{size / 2**20:.1f} MB, above the {limit / 2**20:.0f} MB a mesh, texture or material "
            "file may have (arms' meshes are a few MB): is this the right file?")  # fmt: skip


@dataclass
class MeshCopies:
    """Checked copies of a robot's display files, in a private folder, under neutral names.

    Attributes:
        folder: The private folder (the caller creates and removes it).
    """

    folder: Path
    _count: int = field(default=0, init=False)

    def _new(self, suffix: str) -> Path:
        self._count += 1
        return self.folder / f"f{self._count}{suffix.lower()}"

    def _write(self, suffix: str, data: bytes) -> Path:
        path = self._new(suffix)
        path.write_bytes(data)
        return path

    def add(self, filename: str, trees: Trees) -> tuple[Path, list[str]]:
        """Check the URDF mesh ``filename`` and what it refers to; copy what may be shown.

        Returns:
            The copy to load, and one note per reference dropped from it.

        Raises:
            RefusedFileError: The mesh itself may not be shown (missing, outside, unknown
                format, or a glTF buffer outside the trees).
        """
        path, roots = trees.locate(filename)
        suffix = path.suffix.lower()
        if suffix not in MESH_FORMATS:
            raise RefusedFileError(
                f"format {suffix or '(none)'} is not shown; convert it to one of "
                f"{', '.join(MESH_FORMATS)}"
            )
        data = read_display_file(_real(path))
        base = path.parent
        if suffix == ".dae":
            data, notes = self._collada(data, base, roots)
        elif suffix == ".obj":
            data, notes = _obj(data, base, roots)
        elif suffix == ".gltf":
            doc, notes = self._gltf_json(_json(data), base, roots)
            data = json.dumps(doc).encode()
        elif suffix == ".glb":
            data, notes = self._glb(data, base, roots)
        else:  # .stl, .ply, .off name no other file
            notes = []
        return self._write(suffix, data), notes

    def _collada(self, data: bytes, base: Path, roots: tuple[Path, ...]) -> tuple[bytes, list]:
        """A COLLADA file whose images are checked copies (or a blank pixel)."""
        try:
            root = ET.fromstring(data)
        except ET.ParseError as exc:
            raise RefusedFileError(f"unreadable: {exc}") from None
        # Pinocchio's DaeMeshGeometry inlines every init_from under the first COLLADA 1.4
        # library_images (read from disk, beside the mesh): those get copies. meshcat's
        # ColladaLoader fetches any other image by its URL: those become data: URIs.
        library = root.find(f"{_COLLADA_14}library_images")
        by_pinocchio = (
            [e for e in library.iter() if "init_from" in e.tag] if library is not None else []
        )
        inlined = {id(e) for e in by_pinocchio}
        holders = by_pinocchio + [
            h
            for image in root.iter()
            if _local(image.tag) == "image"
            for h in _image_refs(image)
            if id(h) not in inlined
        ]
        if not holders:
            return data, []
        notes = []
        for holder in holders:
            text = (holder.text or "").strip()
            suffix = ".png"
            try:
                if text.startswith("data:"):
                    content = _data_uri(text)
                else:
                    real = reference(text, base, roots)
                    content, suffix = read_display_file(real), real.suffix or ".png"
            except RefusedFileError as why:
                notes.append(f"texture {text!r} dropped ({why})")
                content = BLANK_PNG
            if id(holder) in inlined:
                holder.text = self._write(suffix, content).name
            else:
                holder.text = _as_data_uri(suffix, content)
        return _xml_bytes(root), notes

    def _gltf_json(self, doc: dict, base: Path, roots: tuple[Path, ...]) -> tuple[dict, list]:
        """A glTF document whose buffers are checked copies and whose images are blank."""
        notes: list[str] = []
        for buffer in _entries(doc, "buffers"):
            uri = buffer.get("uri")
            if isinstance(uri, str) and not uri.startswith("data:"):
                try:
                    real = reference(uri, base, roots)
                except RefusedFileError as why:
                    raise RefusedFileError(f"buffer {uri!r} {why}") from None
                buffer["uri"] = self._write(".bin", read_display_file(real)).name
        for image in _entries(doc, "images"):
            uri = image.get("uri")
            if isinstance(uri, str) and not uri.startswith("data:"):
                try:
                    reference(uri, base, roots)
                except RefusedFileError as why:
                    notes.append(f"image {uri!r} dropped ({why})")
                image["uri"] = BLANK_PNG_URI  # glTF images are not shown (see module doc)
        return doc, notes

    def _glb(self, data: bytes, base: Path, roots: tuple[Path, ...]) -> tuple[bytes, list]:
        """A GLB file whose JSON chunk went through :meth:`_gltf_json`."""
        if len(data) < 20 or data[:4] != _GLB_MAGIC:
            raise RefusedFileError("unreadable: not a GLB file (no glTF header)")
        chunks, offset = [], 12
        while offset + 8 <= len(data):
            size, kind = struct.unpack_from("<II", data, offset)
            chunks.append((kind, data[offset + 8 : offset + 8 + size]))
            offset += 8 + size
        if not chunks or chunks[0][0] != _GLB_JSON:
            raise RefusedFileError("unreadable: GLB file without a JSON chunk")
        doc, notes = self._gltf_json(_json(chunks[0][1]), base, roots)
        text = json.dumps(doc).encode()
        chunks[0] = (_GLB_JSON, text + b" " * (-len(text) % 4))
        body = b"".join(struct.pack("<II", len(c) + (-len(c) % 4), k) + c + b"\0" * (-len(c) % 4)
                        for k, c in chunks)  # fmt: skip
        return data[:8] + struct.pack("<I", 12 + len(body)) + body, notes


def _xml_bytes(root: ET.Element) -> bytes:
    """``root`` as XML with its own namespace as the default one (``<COLLADA xmlns=...>``).

    ElementTree would write ``ns0:`` prefixes, which three.js's ColladaLoader (it looks
    elements up by tag name) does not understand.
    """
    if root.tag.startswith("{"):
        namespace, prefix = root.tag[1:].split("}")[0], root.tag.split("}")[0] + "}"
        for element in root.iter():
            if isinstance(element.tag, str) and element.tag.startswith(prefix):
                element.tag = element.tag[len(prefix) :]
        root.set("xmlns", namespace)
    return ET.tostring(root, encoding="utf-8")


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _image_refs(image: ET.Element) -> list[ET.Element]:
    """Elements of a COLLADA ``<image>`` whose text names a file: 1.4 init_from, 1.5 ref."""
    return [
        e
        for e in image.iter()
        if (_local(e.tag) == "init_from" and len(e) == 0) or _local(e.tag) == "ref"
    ]


def _data_uri(text: str) -> bytes:
    """The bytes of a ``data:`` URI (base64 or percent-encoded).

    Raises:
        RefusedFileError: It is malformed.
    """
    head, sep, payload = text.partition(",")
    if not sep:
        raise RefusedFileError("a malformed data: URI")
    if head.endswith(";base64"):
        try:
            return base64.b64decode(payload, validate=False)
        except ValueError:
            raise RefusedFileError("a malformed data: URI") from None
    return unquote(payload).encode("latin-1", errors="replace")


def _as_data_uri(suffix: str, content: bytes) -> str:
    kind = mimetypes.guess_type(f"x{suffix}")[0] or "image/png"
    return f"data:{kind};base64," + base64.b64encode(content).decode("ascii")


def _obj(data: bytes, base: Path, roots: tuple[Path, ...]) -> tuple[bytes, list[str]]:
    """An OBJ file without its statements that name other files, and notes on those outside.

    ``mtllib`` files are read only to report maps outside the trees; nothing shows them.
    """
    notes: list[str] = []
    kept = []
    for line in data.splitlines(keepends=True):
        words = line.split(maxsplit=1)
        if not words or words[0] not in _OBJ_DROPPED:
            kept.append(line)
            continue
        if words[0] == b"mtllib" and len(words) == 2:
            name = words[1].decode("utf-8", errors="replace").strip()
            try:
                mtl = reference(name, base, roots)
            except RefusedFileError as why:
                if str(why) != "not found":
                    notes.append(f"material library {name!r} dropped ({why})")
                continue
            notes += _mtl_notes(mtl, roots)
    return b"".join(kept), notes


def _mtl_notes(mtl: Path, roots: tuple[Path, ...]) -> list[str]:
    """One note per texture map of an .mtl file that is not a local file inside ``roots``."""
    notes = []
    try:
        text = read_display_file(mtl).decode("utf-8", errors="replace")
    except RefusedFileError:
        return []
    for line in text.splitlines():
        words = line.split()
        if len(words) < 2:
            continue
        key = words[0].lower()
        if key.startswith("map_") or key in _MTL_MAPS:
            try:
                reference(words[-1], mtl.parent, roots)
            except RefusedFileError as why:
                if str(why) != "not found":
                    notes.append(f"texture {words[-1]!r} of {mtl.name} dropped ({why})")
    return notes


def _json(data: bytes) -> dict:
    try:
        doc = json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise RefusedFileError(f"unreadable: not JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise RefusedFileError("unreadable: not a glTF document")
    return doc


def _entries(doc: dict, key: str) -> list[dict]:
    items = doc.get(key, [])
    return [e for e in items if isinstance(e, dict)] if isinstance(items, list) else []
