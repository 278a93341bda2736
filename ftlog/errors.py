"""The one exception hierarchy of ftlog: every error a user can cause is an FtlogError."""

from __future__ import annotations

import re

# A numpy scalar's repr in a message ("label np.str_('move left')") says Python, not the data.
_NUMPY_REPR = re.compile(r"\bnp\.(?:str_|bytes_|bool_?|float\d*|int\d*|uint\d*)\(([^()]*)\)")


class FtlogError(Exception):
    """Base class of every error ftlog raises on bad input; the CLI prints it as one line."""

    exit_code = 1

    def __str__(self) -> str:
        """Return the message, numpy scalars written as their values."""
        return _NUMPY_REPR.sub(r"\1", super().__str__())


class SchemaError(FtlogError):
    """Data that does not fit the trial schema (dtypes, lengths, values, units)."""


class FormatError(FtlogError):
    """An input file that no converter can read, or that its converter cannot make sense of."""


class NeedsOptionsError(FormatError):
    """A recording ftlog recognizes but cannot read without options (a table without a header row).

    Found in a folder, it fails its input with the hint, never passed over as no recording.
    """


class OptionsError(FtlogError):
    """Options that contradict each other or do not apply to the input."""

    exit_code = 2


class DatasetError(FtlogError):
    """A dataset folder that is missing, damaged, or not an ftlog dataset."""


class SimulationError(FtlogError):
    """A simulation that went unstable or read what the sensor cannot: its trial is not written."""


class FtlogWarning(UserWarning):
    """Base class of the warnings ftlog gives in Python (a WARNING note, said once)."""


class TrialWarning(FtlogWarning):
    """A trial read carries WARNING notes: values implausible for their units, guessed units, loss."""


class DuplicateInputWarning(FtlogWarning):
    """An input holds the same samples as an earlier one (a bag and its export): it is read once."""


class BugError(FormatError):
    """Reading a file raised what no damaged byte explains: a bug of ftlog's, not of the file."""
