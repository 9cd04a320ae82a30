"""What a participant on the domain sends can not kill a node: service handlers and
parameter callbacks wrapped so that any failure becomes a clear answer, and names from
the network validated before they become file names."""
from __future__ import annotations

import functools
import re
import traceback

SAFE_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,127}")


def safe_id(value: str, what: str = "id") -> str:
    """``value`` if it can be a file name in a directory of ours (letters, digits, '_',
    '.', '-', at most 128, not starting with '.' or '-', no '..'), else ValueError."""
    if not isinstance(value, str) or not SAFE_ID.fullmatch(value) or ".." in value:
        raise ValueError(f"{what}: {value!r} is not a plain name (letters, digits, _ . -, "
                         "at most 128 characters, no '..', no '/')")
    return value


def guarded_service(method):
    """A service callback ``(self, request, response)`` that answers ``success=false``
    with the error, and logs its traceback, when it raises what it did not expect; the
    node keeps serving."""
    @functools.wraps(method)
    def wrapper(self, request, response):
        try:
            return method(self, request, response)
        except Exception as exc:  # noqa: BLE001 - the point: nothing escapes to rclpy
            self.get_logger().error(f"{method.__name__}: unexpected {exc!r}\n"
                                    f"{traceback.format_exc()}")
            response.success = False
            response.message = f"internal error: {exc!r} (the node keeps serving)"
            return response
    return wrapper
