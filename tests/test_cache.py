"""The on-disk cache never trusts a damaged or stale entry."""

from __future__ import annotations

import json

import numpy as np
import pytest

from choreo import cache

ARRAYS = {"a": np.arange(12, dtype=np.float64).reshape(3, 4), "b": np.array([1, 2, 3], dtype=np.int64)}
META = {"files": ["x.bvh"], "fps": 30.0}


@pytest.fixture
def entry(tmp_path):
    key = cache.digest("inputs", 1)
    d = cache.save(tmp_path, "thing", key, 1, ARRAYS, META)
    return tmp_path, key, d


def test_round_trip(entry):
    root, key, _ = entry
    arrays, meta = cache.load(root, "thing", key, 1, required=["a", "b"])
    assert meta == META
    np.testing.assert_array_equal(arrays["a"], ARRAYS["a"])
    np.testing.assert_array_equal(arrays["b"], ARRAYS["b"])


def test_absent_entry_is_not_an_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        cache.load(tmp_path, "thing", cache.digest("nothing"), 1)


def test_truncated_arrays_detected(entry):
    root, key, d = entry
    npz = d / "arrays.npz"
    npz.write_bytes(npz.read_bytes()[: npz.stat().st_size // 2])
    with pytest.raises(cache.CacheError, match="truncated"):
        cache.load(root, "thing", key, 1)


def test_corrupted_arrays_detected(entry):
    root, key, d = entry
    npz = d / "arrays.npz"
    raw = bytearray(npz.read_bytes())
    raw[len(raw) // 2] ^= 0xFF  # same size, one byte flipped
    npz.write_bytes(bytes(raw))
    with pytest.raises(cache.CacheError, match="checksum"):
        cache.load(root, "thing", key, 1)


def test_edited_records_detected(entry):
    root, key, d = entry
    record = json.loads((d / "meta.json").read_text(encoding="utf-8"))
    record["meta"]["fps"] = 60.0  # still valid JSON, arrays untouched
    (d / "meta.json").write_text(json.dumps(record), encoding="utf-8")
    with pytest.raises(cache.CacheError, match="records were changed"):
        cache.load(root, "thing", key, 1)


def test_garbage_meta_detected(entry):
    root, key, d = entry
    (d / "meta.json").write_text("{not json", encoding="utf-8")
    with pytest.raises(cache.CacheError, match="unreadable"):
        cache.load(root, "thing", key, 1)


def test_missing_meta_means_interrupted_write(entry):
    root, key, d = entry
    (d / "meta.json").unlink()
    with pytest.raises(cache.CacheError, match="meta.json is missing"):
        cache.load(root, "thing", key, 1)


def test_other_format_version_is_stale(entry):
    root, key, _ = entry
    with pytest.raises(cache.CacheError, match="format version"):
        cache.load(root, "thing", key, 2)


def test_entry_renamed_under_another_key_is_stale(entry):
    root, key, d = entry
    other = cache.digest("other inputs")
    d.rename(cache.entry_dir(root, "thing", other))
    with pytest.raises(cache.CacheError, match="expected"):
        cache.load(root, "thing", other, 1)


def test_required_array_missing(entry):
    root, key, _ = entry
    with pytest.raises(cache.CacheError, match="missing"):
        cache.load(root, "thing", key, 1, required=["a", "c"])


def test_pickled_objects_are_refused(tmp_path):
    with pytest.raises(TypeError, match="object"):
        cache.save(tmp_path, "thing", cache.digest(1), 1, {"x": np.array([{"a": 1}], dtype=object)}, {})
    assert not any(tmp_path.iterdir()), "a refused write leaves nothing behind"


def test_key_changes_with_every_input():
    base = cache.digest("file-hash", {"threshold": 1.0}, 1)
    assert cache.digest("file-hash", {"threshold": 1.5}, 1) != base
    assert cache.digest("file-hash2", {"threshold": 1.0}, 1) != base
    assert cache.digest("file-hash", {"threshold": 1.0}, 2) != base
    assert cache.digest("file-hash", {"threshold": 1.0}, 1) == base


def test_file_digest_follows_contents(tmp_path):
    p = tmp_path / "f.txt"
    p.write_text("a")
    h1 = cache.file_digest([p])
    p.write_text("b")
    assert cache.file_digest([p]) != h1


def test_file_digest_does_not_depend_on_the_folder(tmp_path):
    # the same files in another checkout or data location keep their cache key
    for d in ("a", "b"):
        (tmp_path / d).mkdir()
        (tmp_path / d / "x.yaml").write_text("punch: 1\n")
    assert cache.file_digest([tmp_path / "a" / "x.yaml"]) == cache.file_digest([tmp_path / "b" / "x.yaml"])


def test_prune_keeps_only_the_current_entry(tmp_path):
    k1, k2 = cache.digest(1), cache.digest(2)
    cache.save(tmp_path, "thing", k1, 1, ARRAYS, META)
    cache.save(tmp_path, "thing", k2, 1, ARRAYS, META)
    cache.save(tmp_path, "thingy", k1, 1, ARRAYS, META)  # another kind sharing a prefix
    removed = cache.prune(tmp_path, "thing", k2)
    assert [p.name for p in removed] == [f"thing-{k1}"]
    assert cache.entry_dir(tmp_path, "thingy", k1).exists()
    meta = json.loads((cache.entry_dir(tmp_path, "thing", k2) / "meta.json").read_text())
    assert meta["key"] == k2


def test_prune_spares_another_process_write_in_progress(tmp_path):
    import os

    key = cache.digest(1)
    cache.save(tmp_path, "thing", key, 1, ARRAYS, META)
    fresh = tmp_path / f".thing-{cache.digest(2)}.abc"  # another process is writing this entry now
    old = tmp_path / f".thing-{cache.digest(3)}.def"  # left behind by an interrupted write long ago
    for d in (fresh, old):
        d.mkdir()
        (d / "arrays.npz").write_bytes(b"partial")
    past = os.stat(old).st_mtime - cache.STALE_WRITE_SECONDS - 60
    os.utime(old, (past, past))
    cache.prune(tmp_path, "thing", key)
    assert fresh.exists() and not old.exists()



@pytest.mark.parametrize("squatter", ["file", "link loop"])
def test_a_file_or_link_where_an_entry_goes_is_replaced(tmp_path, squatter):
    import os

    key = cache.digest("inputs", 2)
    d = cache.entry_dir(tmp_path, "thing", key)
    if squatter == "file":
        d.write_text("not an entry")
    else:
        os.symlink(d, d)  # points at itself
    with pytest.raises((cache.CacheError, FileNotFoundError)):  # not trusted, or as if absent: rebuilt
        cache.load(tmp_path, "thing", key, 1)
    cache.save(tmp_path, "thing", key, 1, ARRAYS, META)  # the next build writes its entry
    assert cache.load(tmp_path, "thing", key, 1)[1] == META
