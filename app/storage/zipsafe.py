"""Zip safety: an uploaded zip is unpacked only if every member is a plain file that stays inside the
archive, within the caps on member count and decompressed size.

Refused (InvalidInputError, or PayloadTooLargeError over a cap): symbolic links, absolute or
non-portable paths, `..`, encrypted members, devices and other special files, two members with one
path (case-insensitively), a file with the path of another member's folder (`x` beside `x/y`), paths
deeper than MAX_PATH_DEPTH folders or longer than the filesystem allows (a part over MAX_PART_BYTES,
the whole over MAX_PATH_BYTES: checked on the names, before anything is written), and zips that do not
hold exactly one `.urdf`.
"""

from __future__ import annotations

import io
import os
import re
import stat
import zipfile
from pathlib import Path, PurePosixPath

from app.core.errors import InvalidInputError, PayloadTooLargeError

MAX_PATH_DEPTH = 32  # folders in one member's path
MAX_PART_BYTES = 255  # UTF-8 bytes of one path part (NAME_MAX of common filesystems)
MAX_PATH_BYTES = 1024  # UTF-8 bytes of one member's whole path (well inside PATH_MAX with the data folder)


def member_path(info: zipfile.ZipInfo) -> PurePosixPath | None:
    """The member's relative path, or None for a folder; InvalidInputError for unsafe members."""
    name = info.filename
    mode = info.external_attr >> 16
    if stat.S_ISLNK(mode):
        raise InvalidInputError(f"zip member {name!r} is a symbolic link; links are not allowed", field="file")
    if "\\" in name or "\x00" in name or name.startswith("/") or re.match(r"^[A-Za-z]:", name):
        raise InvalidInputError(f"zip member {name!r} has an absolute or non-portable path", field="file")
    _check_path_shape(name)
    parts = PurePosixPath(name).parts
    if ".." in parts:
        raise InvalidInputError(f"zip member {name!r} leaves the archive ('..' in its path)", field="file")
    if info.flag_bits & 0x1:
        raise InvalidInputError(f"zip member {name!r} is encrypted", field="file")
    if info.is_dir():
        return None
    if mode and not stat.S_ISREG(mode) and stat.S_IFMT(mode):
        raise InvalidInputError(f"zip member {name!r} is not a regular file", field="file")
    parts = tuple(p for p in parts if p not in ("", "."))
    return PurePosixPath(*parts) if parts else None


def _check_path_shape(name: str) -> None:
    """PayloadTooLargeError for a member path too deep or too long to unpack (checked on the name only)."""
    short = name if len(name) <= 80 else name[:60] + "..." + name[-17:]
    parts = [p for p in name.split("/") if p not in ("", ".")]
    if len(parts) > MAX_PATH_DEPTH + 1:
        raise PayloadTooLargeError(
            f"zip member {short!r} is {len(parts) - 1} folders deep, more than the cap of {MAX_PATH_DEPTH}",
            field="file",
        )
    if len(name.encode()) > MAX_PATH_BYTES:
        raise PayloadTooLargeError(
            f"zip member {short!r} has a path of {len(name.encode())} bytes, more than the cap of {MAX_PATH_BYTES}",
            field="file",
        )
    longest = max((len(p.encode()) for p in parts), default=0)
    if longest > MAX_PART_BYTES:
        raise PayloadTooLargeError(
            f"zip member {short!r} has a path part of {longest} bytes, more than the cap of {MAX_PART_BYTES}",
            field="file",
        )


def _check_no_file_folder_clash(paths: list[PurePosixPath]) -> None:
    """InvalidInputError if a file's path is also a folder of another member (`x` beside `x/y`)."""
    files = {str(p).lower() for p in paths}
    for p in paths:
        for folder in list(p.parents)[:-1]:  # every proper parent but '.'
            if str(folder).lower() in files:
                raise InvalidInputError(
                    f"zip member {str(folder)!r} is a file and also the folder of {str(p)!r}", field="file"
                )


def extract_zip(data: bytes, dest: Path, *, max_files: int, max_unzipped_bytes: int) -> Path:
    """Extract a checked zip into `dest` (every file fsynced); returns the path of its one URDF.

    `max_files` caps the members, `max_unzipped_bytes` their decompressed size: the declared sizes are
    checked first, and the bytes actually written are counted, so a lying header cannot pass either."""
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
        infos = archive.infolist()
    except (zipfile.BadZipFile, ValueError, EOFError) as exc:
        raise InvalidInputError(f"the upload is not a readable zip file: {exc}", field="file") from None
    members = [(info, p) for info in infos if (p := member_path(info)) is not None]
    if len(members) > max_files:
        raise PayloadTooLargeError(f"zip holds {len(members)} files, more than the cap of {max_files}", field="file")
    declared = sum(info.file_size for info, _ in members)
    if declared > max_unzipped_bytes:
        raise PayloadTooLargeError(
            f"zip unpacks to {declared} bytes, more than the cap of {max_unzipped_bytes}", field="file"
        )
    if len({str(p).lower() for _, p in members}) != len(members):
        raise InvalidInputError("zip holds two members with the same path", field="file")
    paths = [p for _, p in members]
    _check_no_file_folder_clash(paths)
    top = {p.parts[0] for p in paths}
    strip = 1 if len(top) == 1 and all(len(p.parts) > 1 for p in paths) else 0
    budget = max_unzipped_bytes
    root = dest.resolve()
    for info, path in members:
        target = dest.joinpath(*path.parts[strip:])
        if not target.resolve().is_relative_to(root):
            raise InvalidInputError(f"zip member {info.filename!r} leaves the archive", field="file")
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            with archive.open(info) as src, open(target, "xb") as out:
                while chunk := src.read(1 << 16):
                    budget -= len(chunk)
                    if budget < 0:
                        raise PayloadTooLargeError(
                            f"zip unpacks to more than the cap of {max_unzipped_bytes} bytes", field="file"
                        )
                    out.write(chunk)
                out.flush()
                os.fsync(out.fileno())
        except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, EOFError) as exc:
            raise InvalidInputError(f"zip member {info.filename!r} cannot be read: {exc}", field="file") from None
        except (FileExistsError, NotADirectoryError, IsADirectoryError):
            raise InvalidInputError(f"zip member {info.filename!r} clashes with another member", field="file") from None
    urdfs = sorted(p for p in dest.rglob("*") if p.suffix.lower() == ".urdf" and p.is_file())
    if len(urdfs) != 1:
        found = ", ".join(p.relative_to(dest).as_posix() for p in urdfs) or "none"
        raise InvalidInputError(f"the zip must hold exactly one .urdf file, found: {found}", field="file")
    return urdfs[0]


def safe_name(filename: str, default_ext: str) -> str:
    """A file name for the upload's URDF: its stem reduced to [A-Za-z0-9._-], at most 64 characters, + `default_ext`."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", Path(display_name(filename)).stem).strip("._") or "hand"
    return stem[:64] + default_ext


def display_name(filename: str | None) -> str:
    """The last part of an uploaded file's name (either slash), at most 200 characters, for messages and manifests."""
    return PurePosixPath((filename or "upload").replace("\\", "/")).name[:200] or "upload"
