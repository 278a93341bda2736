"""Trials written back out as other tools read them: CSV, ROS 1/2 bags, MCAP and .rrd."""

from typing import TYPE_CHECKING

if not TYPE_CHECKING:  # the names of the module this package was, deprecated (ftlog.moved)
    from ftlog.moved import old_names

    __getattr__ = old_names(__name__)
