"""Names made from user and asset strings: the one rule for USD names, file names and regexes.

Every string that becomes a USD prim name or a joint name (prim, display, object and material
names from the asset) goes through :func:`identifier`; every user regex through
:func:`match_pattern`; the output file name through :func:`default_output`. Standard library
only: the CLI imports this before anything heavy.

The rule for a USD name (OpenUSD 24.03+ accepts UTF-8 identifiers: the first character
``XID_Start`` or ``_``, the others ``XID_Continue``):

* the text is NFC-normalised (a name typed on macOS and on Windows gives the same bytes);
* characters that cannot appear in an identifier (spaces, dots, dashes, brackets, emoji, the
  katakana middle dot) become ``_``, and marks (accents, variation selectors) whose base character
  went go with it; with ``ascii_only`` each run of non-ASCII characters becomes
  ``u`` and their code points in hex (``前髪`` -> ``u524d_9aea``); Japanese and other letters are
  kept otherwise (``Tf.MakeValidIdentifier`` is not used: it turns them into underscores);
* runs of ``_`` collapse to one and leading / trailing ``_`` go; an empty result is the fallback;
* a name that would start with a digit (or another non-start character) gets a leading ``_``
  (``1_mat1`` -> ``_1_mat1``);
* with ``max_bytes``, a longer name keeps its start and gets ``_`` and 6 hex digits of a hash of
  the whole name, so long names stay distinct and the result depends on nothing but the name.

Python's ``str.isidentifier`` implements the XID classes; on CPython 3.11 (Unicode 14) every
character it accepts is also accepted by usd-core 26 (Unicode 15.1), checked over all code points.
Characters whose class changed in Unicode 15.1 are pinned as invalid (:data:`_PINNED_INVALID`) so
a name does not depend on the Python version.
"""

from __future__ import annotations

import re
import unicodedata
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path

# Matched against a prim's path, display name and source object name (adapters keep the
# original, perhaps Japanese, name in customData), case-insensitively.
DEFAULT_MATCH = (
    r"hair|髪|bangs?|fringe|pony_?tail|twin_?tails?|braids?|ahoge|前髪|後髪|横髪|アホ毛|もみあげ"
)

# Things worn on the head that are not strands (bands, clips, ornaments, hats, ears, horns ...):
# matched against a prim's own names and its material names (not its path: hair under a
# "Hair" Xform is still hair), case-insensitively. Short words must stand alone ("bow", not
# "elbow"; "pin", not "spine"); words hair tools glue on ("hairband", "HairClip") need not.
ACCESSORY_MATCH = (
    r"band|clip|ornament|access|(^|[^a-z])acc|scrunchie|ribbon|tiara|helmet|goggle|glasses"
    r"|horn|flower|jewel|earring|piercing|headphone|headset|kanzashi|bandana|barrette"
    r"|(^|[^a-z])(bows?|ties?|pins?|hats?|ears?|masks?)([^a-z]|$)"
    r"|hair_?(tie|pin|bow)|髪飾|飾り|ヘアバンド|カチューシャ|リボン|ピン|帽子|眼鏡|メガネ|耳|角|アクセ"
)
# Joints of the face below a head joint: what hair is not skinned to.
FACIAL_JOINT = (
    r"eye|jaw|tongue|teeth|tooth|mouth|lip|brow|lid|lash|cheek|nose|chin|face"
    r"|(^|[^a-z])ears?([^a-z]|$)|目|眉|舌|口|顎|歯|頬|鼻"
)
# End joints hanging off a bone (``HeadTop_End``, ``head_end``, ``Head_Nub``): not hair.
END_JOINT = r"(^|[^a-z])(end|top|nub|tip)([^a-z]|$)|_end$|end$"

USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
OUTPUT_SUFFIX = ".hairrig.usda"

# Joint labels are the stems of leaf names ``<label>_<chain>_<joint>``: Blender keeps 63 bytes of
# a bone or vertex-group name, so a label leaves room for the numbers (and a dedupe suffix).
JOINT_LABEL_BYTES = 40

# XID_Continue only from Unicode 15.1 (zero-width joiners, katakana middle dots): replaced on
# every Python so the same name gives the same identifier everywhere.
_PINNED_INVALID = frozenset("\u200c\u200d\u30fb\uff65")
_UNDERSCORES = re.compile(r"_+")


def _continues(ch: str) -> bool:
    return ch == "_" or (ch not in _PINNED_INVALID and ("a" + ch).isidentifier())


def _starts(ch: str) -> bool:
    return ch == "_" or (ch not in _PINNED_INVALID and ch.isidentifier())


def is_identifier(name: str) -> bool:
    """Whether ``name`` is already a name :func:`identifier` could return (non-empty, valid)."""
    return bool(name) and _starts(name[0]) and all(_continues(c) for c in name[1:])


def identifier(
    text: object, *, fallback: str = "_", ascii_only: bool = False, max_bytes: int | None = None
) -> str:
    """A valid, readable USD identifier made from ``text`` (see the module notes for the rule).

    Parameters
    ----------
    text : the original name (anything ``str()`` accepts; ``None`` counts as empty)
    fallback : the result when nothing of ``text`` survives; must itself be an identifier
    ascii_only : spell non-ASCII characters as ``u<hex>`` (prim names of adapter stages, read
        by older USD builds) instead of keeping them
    max_bytes : the longest UTF-8 result; longer names are cut and given a hash suffix

    Examples
    --------
    ``"1_mat1"`` -> ``"_1_mat1"``, ``"Hair Front.001"`` -> ``"Hair_Front_001"``,
    ``"前髪"`` -> ``"前髪"`` (``ascii_only``: ``"u524d_9aea"``), ``""`` -> ``fallback``.
    """
    if not is_identifier(fallback):
        raise ValueError(f"fallback {fallback!r} is not an identifier")
    raw = unicodedata.normalize("NFC", "" if text is None else str(text))
    out: list[str] = []
    run: list[str] = []
    for ch in raw:
        if ascii_only and ord(ch) >= 128:
            run.append(f"{ord(ch):x}")
            continue
        if run:
            out.append("_u" + "_".join(run) + "_")
            run.clear()
        if not _continues(ch):
            out.append("_")
        elif unicodedata.category(ch)[0] == "M" and (not out or out[-1] == "_"):
            continue  # a mark (accent, variation selector) whose base character went
        else:
            out.append(ch)
    if run:
        out.append("_u" + "_".join(run))
    name = _UNDERSCORES.sub("_", "".join(out)).strip("_") or fallback
    if not _starts(name[0]):
        name = "_" + name
    if max_bytes is not None and len(name.encode("utf-8")) > max_bytes:
        name = _shorten(name, max_bytes)
    return name


def _shorten(name: str, max_bytes: int) -> str:
    import hashlib  # only for long names; kept off the CLI's start-up

    digest = hashlib.sha1(name.encode("utf-8")).hexdigest()[:6]
    keep = max(max_bytes - len(digest) - 1, 1)
    head = name.encode("utf-8")[:keep].decode("utf-8", "ignore").rstrip("_")
    return f"{head or '_'}_{digest}"


def joint_label(name: object) -> str:
    """The stem of a mesh's joint names (``bangs`` -> joints ``bangs_0_0``, ``bangs_0_1``, ...),
    from its display or prim name: a UTF-8 identifier of at most :data:`JOINT_LABEL_BYTES`."""
    return identifier(name, fallback="hair", max_bytes=JOINT_LABEL_BYTES)


def match_pattern(text: str, option: str = "--match") -> re.Pattern[str]:
    """A user's regex, compiled case-insensitively; a bad one is a usage error naming ``option``."""
    from .errors import UsageError

    if not isinstance(text, str):
        raise UsageError(f"{option} must be a string, got {text!r}")
    try:
        return re.compile(text, re.IGNORECASE)
    except re.error as exc:
        raise UsageError(f"{option} is not a valid regular expression: {exc}") from None


def default_output(input_path: Path) -> Path:
    """``<input stem>.hairrig.usda`` beside the input (``char.usd`` -> ``char.hairrig.usda``)."""
    from pathlib import Path  # not at the top: the CLI's start-up does without it

    input_path = Path(input_path)
    name = input_path.name
    stem = name[: -len(input_path.suffix)] if input_path.suffix else name
    return input_path.with_name(f"{stem}{OUTPUT_SUFFIX}")
