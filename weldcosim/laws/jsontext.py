"""JSON text of the FMU string parameters (seam, schedule)."""
import json


def dumps(value):
    """Compact JSON text."""
    return json.dumps(value, separators=(",", ":"))


def loads(text, error, what):
    """Parse JSON text; raise ``error`` naming ``what`` if it is not valid JSON."""
    try:
        return json.loads(text)
    except (TypeError, json.JSONDecodeError) as exc:
        raise error(f"{what}: not valid JSON ({exc})") from None
