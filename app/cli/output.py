"""How every sub-command hands back its JSON: stdout, or a file written atomically."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from app.core.atomic import write_text_atomic
from app.core.errors import InputError


def emit_json(payload: Any, output: Path | None, *, field: str = "--output") -> None:
    """Print ``payload`` as indented JSON, or write it to ``output`` (never half-written)."""
    text = json.dumps(payload, indent=2) + "\n"
    if output is None:
        sys.stdout.write(text)
        return
    output = Path(output)
    if output.is_dir():
        raise InputError(f"{output} is a directory; give a file name", field=field)
    try:
        write_text_atomic(output, text)
    except OSError as error:
        raise InputError(f"cannot write {output}: {error.strerror}", field=field) from error
