"""KEY=VALUE lists of the command line (`--meta a=1,b=x`, `--map Fx=col`), parsed with the option named."""

from __future__ import annotations

from ftlog.errors import OptionsError


def parse_pairs(items: list[str] | tuple[str, ...], option: str) -> dict[str, str]:
    """Parse ['a=1', 'b=x'] (or 'a=1,b=x' items) into a dict, naming the option on errors."""
    pairs: dict[str, str] = {}
    for item in items:
        for raw_part in item.split(","):
            part = raw_part.strip()
            if not part:
                continue
            if "=" not in part:
                raise OptionsError(f"{option} item {part!r} is not KEY=VALUE")
            key, value = (s.strip() for s in part.split("=", 1))
            pairs[key] = value
    return pairs
