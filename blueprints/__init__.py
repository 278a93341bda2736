"""Rerun layouts of ftlog as code: functions that return `rerun.blueprint.Blueprint` objects."""
