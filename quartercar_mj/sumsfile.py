"""The line format of ``SHA256SUMS`` manifests, as GNU ``sha256sum`` writes and reads it.

Imports nothing of the project: :mod:`quartercar_mj.atomic` (which folder entries a
command wrote) and :mod:`quartercar_mj.integrity` (writing and checking manifests) both
read manifests with it.
"""

from __future__ import annotations

SUMS_NAME = "SHA256SUMS"


def sums_line(digest: str, name: str) -> str:
    """One manifest line as GNU ``sha256sum`` writes it: a name holding a backslash, a
    newline or a carriage return is escaped and the line starts with a backslash."""
    if any(c in name for c in "\\\n\r"):
        escaped = name.replace("\\", "\\\\").replace("\n", "\\n").replace("\r", "\\r")
        return f"\\{digest}  {escaped}\n"
    return f"{digest}  {name}\n"


def manifest_lines(text: str) -> list[str]:
    """The lines of a manifest's text as ``sha256sum -c`` reads them: split at ``\\n`` only
    (a name may hold U+2028, U+0085 or a form feed, which :meth:`str.splitlines` splits
    at), one trailing ``\\r`` dropped, no empty last line."""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [line.removesuffix("\r") for line in lines]


def _unescape(name: str) -> str | None:
    """A GNU-escaped name (the line started with a backslash): ``\\``, ``\n``, ``\r``."""
    out, i = [], 0
    while i < len(name):
        if name[i] == "\\":
            nxt = name[i + 1 : i + 2]
            if nxt not in ("\\", "n", "r"):
                return None
            out.append({"\\": "\\", "n": "\n", "r": "\r"}[nxt])
            i += 2
        else:
            out.append(name[i])
            i += 1
    return "".join(out)


def parse_sums_line(line: str) -> tuple[str, str] | None:
    """``(digest, name)`` of a GNU ``sha256sum`` line (text ``"  "`` or binary ``" *"`` mode,
    a leading backslash for an escaped name), or None if it is not one."""
    escaped = line.startswith("\\")
    body = line[1:] if escaped else line
    digest, sep, name = body[:64], body[64:66], body[66:]
    if len(digest) != 64 or sep not in ("  ", " *") or not name:
        return None
    if any(c not in "0123456789abcdefABCDEF" for c in digest):
        return None
    if escaped:
        unescaped = _unescape(name)
        if unescaped is None:
            return None
        name = unescaped
    return digest.lower(), name
