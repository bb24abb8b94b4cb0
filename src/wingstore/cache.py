"""Content-addressed disk cache of the expensive, store- and speed-independent build: data, never code.

The key is the SHA-256 of the package version, its source files and every input the
cached object depends on (as JSON), so a changed input — or a new version of the
code — builds anew, and the same inputs load the stored object (plate modes, lattice
and its eigen-decomposition, a von Kármán factor or a large-deflection model).

Format.  An entry ``KEY.npz`` is an uncompressed NumPy archive (``numpy.load`` reads it
with ``allow_pickle=False``; wingstore reads it as views of one buffer, refusing object
dtypes, the one way an ``.npy`` member holds a pickle, and copies each array it uses to a
64-byte boundary, so that what is computed from an entry does not depend on where in the
file its arrays lay): its
arrays, and ``header``, a UTF-8 JSON document (stored as bytes) that holds the key,
the SHA-256 of the tree and of every array (name, dtype, shape and bytes) and the
*tree*: the cached object's dataclass fields as plain values, arrays by name, sparse
matrices as their CSR arrays, nested dataclasses by class name.  Only the classes of
:data:`CLASSES` and the configuration dataclasses of ``wingstore.config`` can be named;
each is rebuilt through its own constructor from exactly its fields (the
configurations' validation runs again), and values computed once and kept on the
object (``functools.cached_property`` arrays such as the lattice's static solves) come
back too, so every process works with the same bits.  Objects that cannot be data
(the scikit-fem basis of the plate modes) are not stored; they are rebuilt from the
stored mesh on first use.  Nothing in an entry can name a function or run code.

Trust.  An entry is used only if it is a regular file owned by the user, not writable
by others, whose header names this key and whose digests match its contents, and whose
tree decodes to the expected type; anything else — a planted, damaged, foreign or
wrong-type file — is refused with a warning naming the file, moved aside as
``KEY.npz.refused`` and rebuilt.  The cache directory is made private (mode 0700,
whatever the umask) and entries are written 0600 through
:func:`wingstore.io.files.atomic_write` (whole or not at all, never through a link).
A directory owned by someone else is not used.

One build per entry.  :func:`load_or_build` builds a missing entry under an exclusive lock of its own
(``.KEY.lock`` in the cache directory, ``flock``, released when the process ends however it ends), so processes
that need the same entry at the same time — the workers of a report or a test run, two commands started
together — build it once: the others wait and load it.

Location: ``$WINGSTORE_CACHE_DIR``, else ``$XDG_CACHE_HOME/wingstore``, else
``~/.cache/wingstore``.  ``WINGSTORE_CACHE=off`` disables it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import importlib
import io
import json
import logging
import math
import os
import stat
import zipfile
from functools import cached_property
from pathlib import Path

import numpy as np

from .io.files import OutputError, atomic_write, clean_debris

try:
    import fcntl
except ImportError:  # not POSIX: builds are not serialised between processes
    fcntl = None

log = logging.getLogger(__name__)

__all__ = ["cache_dir", "cache_key", "load", "store", "load_or_build", "enabled", "encode", "decode", "array_digest",
           "CLASSES", "CacheEntryError"]

FORMAT = "wingstore-cache"
FORMAT_VERSION = 1
SUFFIX = ".npz"

#: the classes an entry may hold (besides the configuration dataclasses, ``wingstore.config.configuration_class``)
CLASSES = (
    "wingstore.model:WingModel",
    "wingstore.structure.plate:PlateModes",
    "wingstore.geometry:PlateMesh",
    "wingstore.aero.lattice:VortexLattice",
    "wingstore.aero.lattice:LatticeGeometry",
    "wingstore.aero.rom:LatticeEigen",
    "wingstore.structure.vonkarman:CubicPlateForce",
    "wingstore.structure.large_deflection:LargeDeflectionROM",
)


class CacheEntryError(ValueError):
    """An entry that is not a valid cache entry for the requested key and type (the message says why)."""


def enabled() -> bool:
    """Whether the disk cache is on: ``WINGSTORE_CACHE`` unset or anything but ``off``, ``0``, ``no``, ``false``."""
    return os.environ.get("WINGSTORE_CACHE", "on").lower() not in ("off", "0", "no", "false")


def cache_dir() -> Path:
    """The cache directory: ``WINGSTORE_CACHE_DIR``, else ``$XDG_CACHE_HOME/wingstore`` (default ``~/.cache/wingstore``)."""
    if os.environ.get("WINGSTORE_CACHE_DIR"):
        return Path(os.environ["WINGSTORE_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "wingstore"


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    """Hash of the package's own source, so an edited (unreleased) code never reads a stale entry."""
    h = hashlib.sha256()
    root = Path(__file__).parent
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _plain(obj):
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"__type__": type(obj).__name__, **dataclasses.asdict(obj)}
    return str(obj)


def cache_key(kind: str, obj) -> str:
    """SHA-256 of the package version and source, ``kind`` and ``obj`` (dataclasses, dicts, numbers) as JSON."""
    from . import __version__

    payload = json.dumps({"version": __version__, "code": _code_digest(), "kind": kind, "inputs": obj},
                         sort_keys=True, default=_plain)
    return hashlib.sha256(payload.encode()).hexdigest()[:32]


# --- the schema: dataclasses <-> a JSON tree and named arrays ---------------------------------------

_MODULES = dict(reversed(spec.split(":")) for spec in CLASSES)


@functools.lru_cache(maxsize=None)
def _class(name: str) -> type | None:
    """The class an entry may name ``name`` (one of :data:`CLASSES` or a configuration dataclass), or ``None``.

    Only the module of that class is imported (loading a wing must not import the large-deflection model).
    """
    from . import config

    if name in _MODULES:
        return getattr(importlib.import_module(_MODULES[name]), name)
    return config.configuration_class(name)  # a class registered by wingstore.config.configuration, or None


@functools.lru_cache(maxsize=None)
def _cached_names(cls: type) -> list[str]:
    """The ``cached_property`` attributes of ``cls`` (values kept on the instance once computed)."""
    return sorted(n for k in cls.__mro__ for n, v in vars(k).items() if isinstance(v, cached_property))


def _is_array(value) -> bool:
    return isinstance(value, np.ndarray) and value.dtype.kind in "biufc"


class _Encoder:
    def __init__(self):
        self.arrays: dict[str, np.ndarray] = {}

    def array(self, a: np.ndarray) -> str:
        if not _is_array(a):
            raise TypeError(f"arrays of dtype {a.dtype} are not cached")
        name = f"a{len(self.arrays)}"
        self.arrays[name] = np.ascontiguousarray(a)
        return name

    def node(self, v):
        import scipy.sparse as sp

        if v is None or isinstance(v, (bool, str)):
            return v
        if isinstance(v, np.bool_):
            return bool(v)
        if isinstance(v, (int, np.integer)) and not isinstance(v, np.bool_):
            return int(v)
        if isinstance(v, (float, np.floating)):
            v = float(v)
            return v if math.isfinite(v) else {"float": repr(v)}
        if isinstance(v, np.ndarray):
            return {"array": self.array(v)}
        if sp.issparse(v):
            m = sp.csr_matrix(v)  # the same arrays for a CSR matrix (its bits as they are)
            return {"csr": [self.array(m.data), self.array(m.indices), self.array(m.indptr)],
                    "shape": [int(n) for n in m.shape]}
        if isinstance(v, tuple):
            return {"tuple": [self.node(x) for x in v]}
        if isinstance(v, list):
            return {"list": [self.node(x) for x in v]}
        if isinstance(v, dict):
            if not all(isinstance(k, str) for k in v):
                raise TypeError("dict keys must be strings")
            return {"dict": {k: self.node(x) for k, x in v.items()}}
        cls = type(v)
        if dataclasses.is_dataclass(v) and _class(cls.__name__) is cls:
            fields = {f.name: self.node(getattr(v, f.name)) for f in dataclasses.fields(cls) if f.init}
            cached = {n: self.node(v.__dict__[n]) for n in _cached_names(cls)
                      if n not in fields and _is_array(v.__dict__.get(n))}
            return {"class": cls.__name__, "fields": fields, "cached": cached}
        raise TypeError(f"{cls.__module__}.{cls.__qualname__} cannot be cached")


def _digests(tree_json: bytes, arrays: dict[str, np.ndarray]) -> dict:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = arrays[name]
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(memoryview(np.ascontiguousarray(a)).cast("B"))
    return {"tree": hashlib.sha256(tree_json).hexdigest(), "arrays": h.hexdigest()}


def array_digest(obj) -> str:
    """SHA-256 of every array of ``obj`` (a cacheable object), in field order: the build's own bits.

    Scalars that are not inputs (a build's timing) do not enter, so two builds of the same inputs that
    give the same numbers have the same digest.
    """
    enc = _Encoder()
    enc.node(obj)
    h = hashlib.sha256()
    for a in enc.arrays.values():
        h.update(f"{a.dtype.str}:{a.shape}".encode())
        h.update(memoryview(a).cast("B"))
    return h.hexdigest()


def encode(key: str, obj) -> bytes:
    """The entry for ``obj`` under ``key``: the bytes of an ``.npz`` archive (no pickles)."""
    enc = _Encoder()
    tree = enc.node(obj)
    if not isinstance(tree, dict) or "class" not in tree:
        raise TypeError(f"{type(obj).__name__} cannot be cached")
    tree_json = json.dumps(tree, sort_keys=True, allow_nan=False).encode()
    header = {"format": FORMAT, "format_version": FORMAT_VERSION, "key": key, "class": tree["class"],
              "digest": _digests(tree_json, enc.arrays), "tree": tree_json.decode()}
    buf = io.BytesIO()
    head = np.frombuffer(json.dumps(header, sort_keys=True).encode(), dtype=np.uint8)
    np.savez(buf, header=head, **enc.arrays)
    return buf.getvalue()


ALIGN = 64  #: bytes: every decoded array starts on such a boundary (:func:`_aligned`)


def _aligned(a: np.ndarray) -> np.ndarray:
    """A copy of ``a`` whose data starts on an :data:`ALIGN`-byte boundary.

    The arrays of an entry lie at byte offsets that depend on what precedes them in the file (the header's length:
    a build time with one digit more moves them all), and the last bits of a computation can depend on an array's
    address: vectorised loops and BLAS kernels split their work at alignment boundaries, so a sum is taken in
    another order.  Measured: the paper's flutter speed at y_s/c = 0.29 is 18.33024972833229 or ...3358 m/s with the
    same arrays at two sets of offsets.  Copied to one alignment, the same entry computes the same bits wherever it
    lay.
    """
    buf = np.empty(a.nbytes + ALIGN, np.uint8)
    off = (-buf.ctypes.data) % ALIGN
    fortran = a.flags.f_contiguous and not a.flags.c_contiguous
    out = buf[off:off + a.nbytes].view(a.dtype).reshape(a.shape, order="F" if fortran else "C")
    out[...] = a
    return out


class _Decoder:
    def __init__(self, arrays: dict[str, np.ndarray]):
        self.arrays = arrays
        self.used: set[str] = set()

    def array(self, name) -> np.ndarray:
        if not isinstance(name, str) or name not in self.arrays or name == "header":
            raise CacheEntryError(f"names a missing array {name!r}")
        self.used.add(name)
        return _aligned(self.arrays[name])

    def node(self, n):
        import scipy.sparse as sp

        if n is None or isinstance(n, (bool, int, float, str)):
            return n
        if isinstance(n, dict) and len(n) == 1:
            (tag, v), = n.items()
            if tag == "array":
                return self.array(v)
            if tag == "float" and v in ("nan", "inf", "-inf"):
                return float(v)
            if tag == "tuple" and isinstance(v, list):
                return tuple(self.node(x) for x in v)
            if tag == "list" and isinstance(v, list):
                return [self.node(x) for x in v]
            if tag == "dict" and isinstance(v, dict):
                return {k: self.node(x) for k, x in v.items()}
        if isinstance(n, dict) and set(n) == {"csr", "shape"}:
            data, indices, indptr = (self.array(x) for x in n["csr"])
            if indices.dtype.kind not in "iu" or indptr.dtype.kind not in "iu":
                raise CacheEntryError("a sparse matrix with non-integer indices")
            try:
                m = sp.csr_matrix((data, indices, indptr), shape=tuple(n["shape"]))
                m.check_format(full_check=True)  # indices within bounds: sparse kernels do not check them
                return m
            except (ValueError, TypeError) as exc:
                raise CacheEntryError(f"a damaged sparse matrix ({exc})") from None
        if isinstance(n, dict) and set(n) == {"class", "fields", "cached"}:
            return self.instance(n)
        raise CacheEntryError(f"an unknown node {str(n)[:60]!r}")

    def instance(self, n):
        cls = _class(n["class"]) if isinstance(n["class"], str) else None
        if cls is None:
            raise CacheEntryError(f"names a class that cannot be cached ({str(n['class'])[:60]!r})")
        fields, cached = n["fields"], n["cached"]
        if not isinstance(fields, dict) or not isinstance(cached, dict):
            raise CacheEntryError(f"a damaged {cls.__name__}")
        want = {f.name for f in dataclasses.fields(cls) if f.init}
        if set(fields) != want:
            raise CacheEntryError(f"a {cls.__name__} with fields {sorted(fields)}, not {sorted(want)}")
        if not set(cached) <= set(_cached_names(cls)):
            raise CacheEntryError(f"a {cls.__name__} with unknown values {sorted(set(cached))}")
        try:
            obj = cls(**{k: self.node(v) for k, v in fields.items()})
        except CacheEntryError:
            raise
        except Exception as exc:  # the constructor's own validation (configurations)
            raise CacheEntryError(f"a {cls.__name__} its constructor refuses ({str(exc).splitlines()[0][:120]})") \
                from None
        for k, v in cached.items():
            value = self.node(v)
            if not _is_array(value):
                raise CacheEntryError(f"a {cls.__name__}.{k} that is not an array")
            obj.__dict__[k] = value  # what the cached_property would have computed and kept
        return obj


class _BufferFile(io.RawIOBase):
    """A read-only file over a buffer, without copying it (``io.BytesIO`` copies)."""

    def __init__(self, data):
        self.view = memoryview(data).cast("B")
        self.pos = 0

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = 0) -> int:
        self.pos = max(0, (0, self.pos, len(self.view))[whence] + offset)
        return self.pos

    def tell(self) -> int:
        return self.pos

    def read(self, n: int = -1) -> bytes:
        end = len(self.view) if n is None or n < 0 else min(len(self.view), self.pos + n)
        out = bytes(self.view[self.pos:end])
        self.pos = max(self.pos, end)
        return out


def _npz_arrays(data: bytes | bytearray) -> dict[str, np.ndarray]:
    """The arrays of an uncompressed ``.npz`` in ``data``, as views of it (no copies).

    The zip directory locates each member; its ``.npy`` header (``numpy.lib.format``, parsed as a literal) gives
    dtype and shape, and the array is the member's raw bytes.  Object dtypes — the one way an ``.npy`` holds a
    pickle — are refused, as ``numpy.load(..., allow_pickle=False)`` refuses them.  Contents are checked by the
    entry's SHA-256 digest, not the zip's CRC-32.
    """
    fmt = np.lib.format
    out = {}
    with zipfile.ZipFile(_BufferFile(data)) as zf:
        infos = zf.infolist()
    for info in infos:
        name = info.filename
        if info.compress_type != zipfile.ZIP_STORED or not name.endswith(".npy") or name[:-4] in out:
            raise ValueError(f"member {name[:40]!r} is not a stored .npy array")
        off = info.header_offset
        local = bytes(data[off:off + 30])
        if len(local) < 30 or local[:4] != b"PK\x03\x04":
            raise ValueError(f"member {name[:40]!r} has no local header")
        start = off + 30 + int.from_bytes(local[26:28], "little") + int.from_bytes(local[28:30], "little")
        end = start + info.file_size
        if end > len(data):
            raise ValueError(f"member {name[:40]!r} is truncated")
        head = io.BytesIO(bytes(data[start:min(end, start + 65536 + 16)]))  # the .npy header: at most 64 KiB
        version = fmt.read_magic(head)
        if version == (1, 0):
            shape, fortran, dtype = fmt.read_array_header_1_0(head)
        elif version == (2, 0):
            shape, fortran, dtype = fmt.read_array_header_2_0(head)
        else:
            raise ValueError(f"member {name[:40]!r} has .npy version {version}")
        if dtype.hasobject:
            raise ValueError(f"member {name[:40]!r} is an object array (a pickle)")
        count = math.prod(shape)
        if start + head.tell() + count * dtype.itemsize != end:
            raise ValueError(f"member {name[:40]!r} does not hold its {shape} {dtype} array")
        a = np.frombuffer(data, dtype=dtype, count=count, offset=start + head.tell())
        out[name[:-4]] = a.reshape(shape, order="F" if fortran else "C")
    return out


def decode(data: bytes | bytearray, key: str, expected: type | None = None):
    """The object of an entry's bytes, checked: format, key, digests, schema and type (:class:`CacheEntryError`)."""
    try:
        arrays = _npz_arrays(data)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise CacheEntryError(f"damaged, or not a NumPy archive without pickles ({str(exc).splitlines()[0][:120]})") \
            from None
    head = arrays.pop("header", None)
    try:
        if head is None or head.dtype != np.uint8 or head.ndim != 1:
            raise ValueError("no header")
        header = json.loads(head.tobytes().decode("utf-8"))
        if not isinstance(header, dict):
            raise ValueError("header is not an object")
    except (ValueError, UnicodeDecodeError) as exc:
        raise CacheEntryError(f"no valid header ({exc})") from None
    if header.get("format") != FORMAT or header.get("format_version") != FORMAT_VERSION:
        raise CacheEntryError(f"not a {FORMAT} entry of version {FORMAT_VERSION}")
    if header.get("key") != key:
        raise CacheEntryError(f"holds the entry of another key ({str(header.get('key'))[:40]!r})")
    tree_json = header.get("tree")
    if not isinstance(tree_json, str) or not isinstance(header.get("digest"), dict):
        raise CacheEntryError("no tree or digest")
    if _digests(tree_json.encode(), arrays) != header["digest"]:
        raise CacheEntryError("damaged: its contents do not match their digest")
    if expected is not None and header.get("class") != expected.__name__:
        raise CacheEntryError(f"holds a {str(header.get('class'))[:40]}, not a {expected.__name__}")
    try:
        tree = json.loads(tree_json)
    except ValueError as exc:
        raise CacheEntryError(f"a damaged tree ({exc})") from None
    dec = _Decoder(arrays)
    if not (isinstance(tree, dict) and set(tree) == {"class", "fields", "cached"}):
        raise CacheEntryError("its tree is not an object")
    obj = dec.instance(tree)
    if expected is not None and type(obj) is not expected:
        raise CacheEntryError(f"holds a {type(obj).__name__}, not a {expected.__name__}")
    if dec.used != set(arrays):
        raise CacheEntryError("holds arrays its tree does not name")
    return obj


# --- the directory and its entries --------------------------------------------------------------------

def _private_dir(create: bool) -> Path | None:
    """The cache directory, mode 0700 and owned by the user (made so when ``create``); ``None`` if unusable."""
    d = cache_dir()
    try:
        if create and not d.exists():
            d.parent.mkdir(parents=True, exist_ok=True)
            d.mkdir(mode=0o700, exist_ok=True)
        st = d.stat()
    except FileNotFoundError:
        return None
    except OSError as exc:
        log.warning("model cache %s unusable (%s); building without it", d, exc.strerror or exc)
        return None
    if not stat.S_ISDIR(st.st_mode):
        log.warning("model cache %s is not a directory; building without it", d)
        return None
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        log.warning("model cache %s belongs to another user (uid %d); building without it", d, st.st_uid)
        return None
    if stat.S_IMODE(st.st_mode) != 0o700:
        try:
            os.chmod(d, 0o700)
        except OSError as exc:
            log.warning("model cache %s: cannot make it private (%s); building without it", d, exc.strerror)
            return None
    return d


def _read_entry(path: Path) -> bytes | None:
    """The entry's bytes: a regular file of the user's, not writable by others, not through a link."""
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise CacheEntryError(f"cannot be opened without following links ({exc.strerror})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise CacheEntryError("not a regular file")
        if hasattr(os, "getuid") and st.st_uid != os.getuid():
            raise CacheEntryError(f"belongs to another user (uid {st.st_uid})")
        if st.st_mode & 0o022:
            raise CacheEntryError("is writable by other users")
        data = np.empty(st.st_size, np.uint8)  # writable (the arrays, views of it, are writable as built)
        view, n = memoryview(data), 0
        while n < st.st_size:
            k = os.readv(fd, [view[n:]])
            if k == 0:
                raise CacheEntryError("shorter than its size (being truncated?)")
            n += k
        if os.read(fd, 1):
            raise CacheEntryError("longer than its size (being written?)")
        return data
    finally:
        os.close(fd)


def _refuse(path: Path, reason: str) -> None:
    aside = path.with_name(path.name + ".refused")
    try:
        os.replace(path, aside)
        where = f"moved to {aside.name}"
    except OSError:
        where = "left in place"
    log.warning("cache entry %s refused: %s (%s); rebuilding", path, reason, where)


def load(key: str, expected: type | None = None):
    """The cached object (of type ``expected`` when given), or ``None`` (none, or refused with a warning)."""
    if not enabled():
        return None
    d = _private_dir(create=False)
    if d is None:
        return None
    path = d / f"{key}{SUFFIX}"
    try:
        data = _read_entry(path)
        if data is None:
            return None
        obj = decode(data, key, expected)
    except CacheEntryError as exc:
        _refuse(path, str(exc))
        return None
    log.info("loaded from cache %s", path)
    return obj


def store(key: str, obj) -> None:
    """Write ``obj`` (an instance of :data:`CLASSES`) under ``key``; a failure is a warning, never an error."""
    if not enabled():
        return
    data = _encoded(key, obj)
    if data is not None:
        _write(key, data)


def _encoded(key: str, obj) -> bytes | None:
    """:func:`encode`, or ``None`` with a warning for an object that cannot be data."""
    try:
        return encode(key, obj)
    except TypeError as exc:
        log.warning("not cached: %s", exc)
        return None


def _write(key: str, data: bytes) -> None:
    """The encoded entry ``data`` written under ``key`` (a failure is a warning)."""
    d = _private_dir(create=True)
    if d is None:
        return
    clean_debris(d)
    try:
        atomic_write(d / f"{key}{SUFFIX}", data, what="model cache", mode=0o600)
    except OutputError as exc:  # a read-only or full disk must not stop the run
        log.warning("could not write the model cache (%s)", exc)


@contextlib.contextmanager
def _build_lock(key: str):
    """Hold the exclusive lock of entry ``key`` (nothing held when the cache is off or cannot hold a lock)."""
    d = _private_dir(create=True) if enabled() and fcntl is not None else None
    fd = None
    if d is not None:
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
        try:
            fd = os.open(d / f".{key}.lock", flags, 0o600)
            st = os.fstat(fd)
            if not stat.S_ISREG(st.st_mode) or (hasattr(os, "getuid") and st.st_uid != os.getuid()):
                raise OSError("not a regular file of this user")
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                log.info("waiting for another process building cache entry %s", key)
                fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError as exc:
            log.warning("model cache: no build lock for %s (%s); building without it", key, exc)
            if fd is not None:
                os.close(fd)
            fd = None
    try:
        yield
    finally:
        if fd is not None:
            os.close(fd)  # releases the lock


def load_or_build(key: str, expected: type, build):
    """The entry ``key`` (of type ``expected``), else ``build()`` stored under it.

    A missing entry is built under its lock (module docstring): a process that finds another building it waits,
    then loads what that one stored (or builds it itself, if that one failed or could not store it).  What a build
    returns is its entry decoded, the object a later load gives, with the cache on or off: the first run and every
    later one compute with the same arrays in the same layout (:func:`_aligned`), so to the same bits.
    """
    obj = load(key, expected)
    if obj is not None:
        return obj
    with _build_lock(key):
        obj = load(key, expected)  # built meanwhile by the process that held the lock
        if obj is None:
            obj = build()
            data = _encoded(key, obj)
            if data is None:
                return obj
            if enabled():
                _write(key, data)
            obj = decode(data, key, expected)
    return obj
