"""The whole-body controllers' names, in one place (scenario files, the command line and the controller)."""

from __future__ import annotations

from enum import StrEnum

from uvms_wbc.exceptions import ParameterError


class Mode(StrEnum):
    """``owbc``: one weighted QP; ``hwbc``: strict cascade, stack changes at once; ``cwbc``: strict cascade,
    stack changes blended over their duration (the paper's three controllers)."""

    OWBC = "owbc"
    HWBC = "hwbc"
    CWBC = "cwbc"


MODES: tuple[str, ...] = tuple(m.value for m in Mode)


def mode(name: str | Mode, where: str = "controller") -> Mode:
    """The mode called ``name``, in any case (``CWBC`` as the paper writes it, or ``cwbc``); anything else
    raises, listing the three."""
    try:
        return Mode(str(name).strip().lower())
    except ValueError:
        raise ParameterError(f"{where}: unknown controller '{name}' (choose from {', '.join(MODES)})") from None
