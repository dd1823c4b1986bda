"""Scene dicts as JSON text, numpy values included."""

import json


def _plain(value):
    # numpy scalars and arrays (and anything else with tolist) as lists
    # and numbers.
    tolist = getattr(value, "tolist", None)
    if callable(tolist):
        return tolist()
    raise TypeError(f"Object of type {type(value).__name__} is not JSON serializable")


def dumps(d):
    return json.dumps(d, default=_plain, allow_nan=True)
