"""One error root for everything the user can fix; the CLI maps it to an exit code."""

from __future__ import annotations


class HairRigError(Exception):
    """A problem with the input or the request, reported as one line without a traceback.

    ``where`` names the file (and prim, line or byte offset when known) so a TD running the tool
    over thousands of assets can see at once which one is at fault.
    """

    exit_code = 1

    def __init__(self, message: str, *, file: str | None = None, prim: str | None = None):
        self.message = message
        self.file = file
        self.prim = prim
        super().__init__(self.one_line())

    def one_line(self) -> str:
        where = ":".join(str(p) for p in (self.file, self.prim) if p)
        return f"{where}: {self.message}" if where else self.message


class UsageError(HairRigError):
    """An option or parameter that is out of range, of the wrong type, or does not apply to the
    input; raised before anything is read or written."""

    exit_code = 1


class InputError(HairRigError):
    """The input file is missing, unreadable or malformed."""

    exit_code = 2


class LimitError(InputError):
    """The input would cost more than a limit allows (a decompression bomb, a lying size).

    Refused before the memory is spent; the message names the limit (``--max-input-bytes``,
    ...) so a TD can tell a hostile or oversized file from a broken one.
    """


class NoHairError(HairRigError):
    """The selection rules matched no mesh prim."""

    exit_code = 3


class GeometryError(HairRigError):
    """The hair geometry cannot be rigged (NaN points, no faces, ...)."""

    exit_code = 4


class OutputError(HairRigError):
    """The output cannot be written where asked."""

    exit_code = 5


class ValidationError(HairRigError):
    """The rig fails the checks a DCC needs of it (joint paths, sizes, skinning); nothing is
    written."""

    exit_code = 6
