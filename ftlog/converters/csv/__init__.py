"""CSV inputs: sniffed, planned column by column, read with pyarrow, made into trials."""

from typing import TYPE_CHECKING

if not TYPE_CHECKING:  # the names of the module this package was, deprecated (ftlog.moved)
    from ftlog.moved import old_names

    __getattr__ = old_names(__name__)
