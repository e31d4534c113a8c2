"""Errors of the module layer: one line that names the file and the JSON path, or the chain element.

(They live here because the module layer is new; the lead may move them to
:mod:`modarm.errors` beside the other user-facing errors.)
"""

from __future__ import annotations

from modarm.errors import ModarmError


class ModuleDBError(ModarmError, ValueError):
    """A module database (CoBRA/timor JSON) or a module value is malformed.

    The message is ``FILE: JSON.path: what is wrong``, e.g.
    ``modules.json: modules[3].joints[0].parent: no body 'b7'``.

    Parameters
    ----------
    file : str
        The file (or ``"<memory>"`` for values built in code).
    path : str
        JSON path of the offending value (``""`` for the whole file).
    message : str
        What is wrong, ``expected ..., got ...`` where that is the clearest form.
    """

    def __init__(self, file: str, path: str, message: str):
        self.file = str(file)
        self.path = path
        self.message = message
        where = f"{self.file}: {path}" if path else self.file
        super().__init__(f"{where}: {message}")


class FieldError(ModuleDBError):
    """A value's field is invalid (raised while building a model value; the reader adds the
    file and the path of the enclosing JSON object)."""

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__("<memory>", field, message)


class ChainError(ModarmError, ValueError):
    """A chain of modules is invalid for its module database (unknown module or connector,
    incompatible connection, a base or end effector missing, ...)."""
