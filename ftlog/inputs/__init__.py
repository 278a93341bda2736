"""The one input layer: paths walked into sources, pose files paired, metadata, what an input holds."""

from typing import TYPE_CHECKING

if not TYPE_CHECKING:  # the names of the module this package was, deprecated (ftlog.moved)
    from ftlog.moved import old_names

    __getattr__ = old_names(__name__)
