"""A small, paranoid on-disk cache of plain arrays and JSON.

Every entry is one folder ``<cache>/<kind>-<key>/`` holding ``arrays.npz`` (numpy, loaded with
``allow_pickle=False``) and ``meta.json``.  ``meta.json`` is written last and records the
format version, the key, and the SHA-256 and size of ``arrays.npz``; an entry without a
matching ``meta.json`` does not exist.  Writes go to a temporary folder that is renamed into
place, so a crash mid-write leaves no half entry.

On load, anything off -- missing or truncated files, a checksum mismatch, a different
format version or key, undecodable JSON, arrays missing -- raises :class:`CacheError`,
whose message says what was wrong; callers report it and rebuild.  Nothing read from a
cache is trusted before these checks.

Keys are hashes of everything an entry depends on (:func:`digest`): input file contents,
annotations, parameters and the format version, so a stale entry is simply never looked up;
:func:`load` still verifies the key stored inside the entry.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np


#: A half-written entry folder older than this (s) is a leftover of an interrupted write.
STALE_WRITE_SECONDS = 3600.0


class CacheError(RuntimeError):
    """A cache entry that cannot be trusted; the message names the entry and the problem."""


def digest(*parts: Any) -> str:
    """A stable hex key over JSON-able values, byte strings and numpy arrays."""
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, (bytes, bytearray)):
            h.update(b"b")
            h.update(bytes(part))
        elif isinstance(part, np.ndarray):
            h.update(b"a" + str(part.dtype).encode() + str(part.shape).encode())
            h.update(np.ascontiguousarray(part).tobytes())
        else:
            h.update(b"j" + json.dumps(part, sort_keys=True, default=str).encode())
        h.update(b"\x00")
    return h.hexdigest()[:24]


def file_digest(paths: Iterable[Path]) -> str:
    """Key over the names and contents of files (hashed in the given order).

    Only the file name of each path enters, not its folder: the same files read from another
    checkout or data location give the same key (callers add relative paths where they matter).
    """
    h = hashlib.sha256()
    for p in paths:
        h.update(Path(p).name.encode() + b"\x00")
        with open(p, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()[:24]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def entry_dir(cache_dir: Path, kind: str, key: str) -> Path:
    return Path(cache_dir) / f"{kind}-{key}"


def save(cache_dir: Path, kind: str, key: str, version: int, arrays: Mapping[str, np.ndarray],
         meta: Mapping[str, Any]) -> Path:
    """Write an entry atomically and return its folder; an existing entry is replaced."""
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    final = entry_dir(cache_dir, kind, key)
    tmp = Path(tempfile.mkdtemp(prefix=f".{kind}-{key}.", dir=cache_dir))
    try:
        npz = tmp / "arrays.npz"
        for name, a in arrays.items():
            if np.asarray(a).dtype == object:
                raise TypeError(f"cache array {name!r} has dtype object; only plain arrays are cached")
        np.savez(npz, **{k: np.asarray(v) for k, v in arrays.items()})
        record = {
            "kind": kind,
            "key": key,
            "version": version,
            "arrays_sha256": _sha256(npz),
            "arrays_bytes": npz.stat().st_size,
            "meta": dict(meta),
        }
        record["meta_sha256"] = _meta_sha256(record["meta"])
        (tmp / "meta.json").write_text(json.dumps(record, sort_keys=True), encoding="utf-8")
        if final.is_symlink() or (final.exists() and not final.is_dir()):
            final.unlink()  # a file or a link where the entry goes: never a valid entry
        elif final.exists():
            shutil.rmtree(final, ignore_errors=True)
        try:
            os.replace(tmp, final)
        except OSError:
            if not (final / "meta.json").exists():
                raise
            shutil.rmtree(tmp, ignore_errors=True)  # another process wrote the same entry meanwhile
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def load(cache_dir: Path, kind: str, key: str, version: int,
         required: Iterable[str] = ()) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read and verify an entry; :class:`FileNotFoundError` if absent, :class:`CacheError` if bad."""
    d = entry_dir(Path(cache_dir), kind, key)
    meta_path, npz = d / "meta.json", d / "arrays.npz"
    if not d.exists():
        raise FileNotFoundError(d)
    try:
        record = json.loads(meta_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CacheError(f"{d}: meta.json is missing (interrupted write?)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise CacheError(f"{meta_path}: unreadable ({e})") from None
    if not isinstance(record, dict):
        raise CacheError(f"{meta_path}: not a JSON object")
    if record.get("version") != version:
        raise CacheError(f"{d}: format version {record.get('version')!r}, this choreo writes {version}")
    if record.get("key") != key or record.get("kind") != kind:
        raise CacheError(f"{d}: entry says kind/key {record.get('kind')}/{record.get('key')}, expected {kind}/{key}")
    if not npz.exists():
        raise CacheError(f"{npz}: missing")
    size = npz.stat().st_size
    if size != record.get("arrays_bytes"):
        raise CacheError(f"{npz}: {size} bytes, meta.json says {record.get('arrays_bytes')} (truncated?)")
    if _sha256(npz) != record.get("arrays_sha256"):
        raise CacheError(f"{npz}: checksum mismatch (corrupted)")
    try:
        with np.load(npz, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as e:  # numpy raises many types for damaged archives
        raise CacheError(f"{npz}: cannot be read ({type(e).__name__}: {e})") from None
    missing = [k for k in required if k not in arrays]
    if missing:
        raise CacheError(f"{npz}: arrays {missing} missing")
    meta = record.get("meta")
    if not isinstance(meta, dict):
        raise CacheError(f"{meta_path}: 'meta' is not an object")
    if "meta_sha256" in record and _meta_sha256(meta) != record["meta_sha256"]:  # (entries before it: none)
        raise CacheError(f"{meta_path}: checksum mismatch (its records were changed)")
    return arrays, meta


def _meta_sha256(meta: Mapping[str, Any]) -> str:
    """Checksum of an entry's records, as JSON with sorted keys (what meta.json holds)."""
    return hashlib.sha256(json.dumps(meta, sort_keys=True).encode("utf-8")).hexdigest()


def prune(cache_dir: Path, kind: str, keep_key: str) -> list[Path]:
    """Remove the other entries of ``kind`` (stale versions); returns what was removed."""
    removed = []
    pattern = re.compile(rf"{re.escape(kind)}-[0-9a-f]{{24}}")
    for d in Path(cache_dir).glob(f"{kind}-*"):
        if d.is_dir() and pattern.fullmatch(d.name) and d.name != f"{kind}-{keep_key}":
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
    for d in Path(cache_dir).glob(f".{kind}-*"):
        # leftovers of interrupted writes; a younger one may be another process's write in progress
        try:
            stale = time.time() - d.stat().st_mtime > STALE_WRITE_SECONDS
        except OSError:
            continue
        if stale:
            shutil.rmtree(d, ignore_errors=True)
    return removed
