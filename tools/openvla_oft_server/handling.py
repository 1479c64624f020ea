"""
handling.py: the request handling of server.py, framework- and model-free (stdlib only), so that it can be tested
without torch, fastapi, numpy or OpenVLA-OFT (test_handling.py).

A request goes through, in this order:

1. the shared secret (optional, `--secret_file`): the header `X-ProbeAct-Secret` must equal the secret
   (`hmac.compare_digest`); a missing or wrong one is HTTP 401 with a short JSON error, and nothing else
   about the request is looked at: its body is neither read nor parsed, the model is not called;
2. the route: `POST /act` only (404 for another path, 405 for another method), and a body of at most
   `max_body_bytes` (413);
3. the body: JSON (400 if it is not), an object (422 if not) with deploy.py's keys `full_image`, `state` and
   `instruction` (a string), `wrist_image` optional as deploy.py has it (422 naming what is missing or wrong);
   deploy.py's double encoding `{"encoded": "<JSON text>"}` is unwrapped, and its reply encoded twice;
4. the model (`act`, a callable server.py gives): its reply is HTTP 200. Any exception in it is deploy.py's
   contract, the string "error" with HTTP 200; the traceback goes to the server's log, never to a caller.

Every reply is `(status, body)` with `body` the bytes of a JSON document, for the framework to send as
`application/json`.
"""

import hmac
import json
import logging
import traceback
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Tuple, Union

SECRET_HEADER = "X-ProbeAct-Secret"
ROUTE = "/act"
REQUIRED_KEYS = ("full_image", "state", "instruction")
# Two 256x256x3 uint8 images and an 8-vector are ~0.5 MB in json_numpy's base64: the cap leaves ample room.
DEFAULT_MAX_BODY_BYTES = 64 << 20

Reply = Tuple[int, bytes]
Headers = Union[Mapping[str, str], Iterable[Tuple[str, str]]]

log = logging.getLogger("probeact.server")


class SecretFileError(Exception):
    """The secret file cannot be used: unreadable, empty, or not printable ASCII. The message names the file,
    never its contents."""


def read_secret(path: Union[str, Path]) -> str:
    """The shared secret in `path`: the file's contents stripped of surrounding whitespace.

    Printable ASCII only (what an HTTP header carries unchanged). Raises SecretFileError naming the file when it
    cannot be read, is empty after stripping, or holds anything else.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise SecretFileError(f"cannot read the secret file {path}: {e.strerror or e}") from None
    try:
        # The same whitespace as the Rust client's str::trim on ASCII.
        secret = raw.decode("ascii").strip(" \t\n\r\x0b\x0c")
    except UnicodeDecodeError:
        raise SecretFileError(f"the secret file {path} holds non-ASCII bytes; use printable ASCII") from None
    if not secret:
        raise SecretFileError(f"the secret file {path} is empty")
    if not all(" " <= c <= "~" for c in secret):
        raise SecretFileError(f"the secret file {path} holds control characters; use one line of printable ASCII")
    return secret


def _json(obj: Any) -> bytes:
    return json.dumps(obj).encode("utf-8")


def _error(status: int, message: str) -> Reply:
    return status, _json({"error": message})


def header_values(headers: Headers, name: str) -> list:
    """Every value of header `name` (case-insensitive), for a mapping or a list of (name, value) pairs."""
    getlist = getattr(headers, "getlist", None)
    if callable(getlist):  # starlette's Headers: a mapping that keeps repeated headers
        return list(getlist(name))
    items = headers.items() if isinstance(headers, Mapping) else headers
    return [v for k, v in items if k.lower() == name.lower()]


class Handler:
    """The request handling of the policy server: the secret, the route, the body, then `act`.

    `act(observation) -> reply` does the model work (server.py: get_vla_action plus the hidden states); `loads`
    parses the body's bytes (server.py: json_numpy's, which turns the arrays into numpy arrays; only ever called
    on an authenticated request), `dumps` writes a reply (server.py: json_numpy's). `secret` None: no secret
    required.
    """

    def __init__(
        self,
        act: Callable[[dict], Any],
        secret: Optional[str] = None,
        loads: Callable[[bytes], Any] = json.loads,
        dumps: Callable[[Any], str] = json.dumps,
        max_body_bytes: int = DEFAULT_MAX_BODY_BYTES,
    ) -> None:
        if secret is not None and not secret:
            raise ValueError("an empty secret would let every request through; pass None for no secret")
        self._act = act
        self._secret = None if secret is None else secret.encode("ascii")
        self._loads = loads
        self._dumps = dumps
        self.max_body_bytes = max_body_bytes

    def __repr__(self) -> str:
        # Never the secret itself.
        return f"Handler(secret={'set' if self._secret else 'none'}, max_body_bytes={self.max_body_bytes})"

    @property
    def requires_secret(self) -> bool:
        return self._secret is not None

    def authorized(self, headers: Headers) -> bool:
        """Whether the request carries the secret (always true when none is configured)."""
        if self._secret is None:
            return True
        values = header_values(headers, SECRET_HEADER)
        if len(values) != 1:
            return False
        given = values[0].strip().encode("utf-8", "replace")
        return hmac.compare_digest(given, self._secret)

    def refuse(self, method: str, path: str, headers: Headers) -> Optional[Reply]:
        """Steps 1 and 2, before the body is read: the reply that refuses the request, or None to go on."""
        if not self.authorized(headers):
            log.warning("refused a request: missing or wrong %s header", SECRET_HEADER)
            return _error(401, f"unauthorized: missing or wrong {SECRET_HEADER} header")
        if path != ROUTE:
            return _error(404, f"not found: only POST {ROUTE} is served")
        if method.upper() != "POST":
            return _error(405, f"method not allowed: only POST {ROUTE} is served")
        declared = header_values(headers, "Content-Length")
        if declared:
            try:
                length = int(declared[0])
            except ValueError:
                return _error(400, "bad Content-Length header")
            if length > self.max_body_bytes:
                return _error(413, f"request body of {length} bytes is over the limit of {self.max_body_bytes}")
        return None

    def answer(self, body: bytes) -> Reply:
        """Steps 3 and 4 on an admitted request's body."""
        if len(body) > self.max_body_bytes:
            return _error(413, f"request body of {len(body)} bytes is over the limit of {self.max_body_bytes}")
        try:
            payload = self._loads(body)
        except Exception as e:  # noqa: BLE001  (whatever the parser raises, the caller sent bad JSON)
            return _error(400, f"the request body is not JSON ({type(e).__name__})")
        double_encode = isinstance(payload, dict) and "encoded" in payload
        if double_encode:
            if len(payload) != 1 or not isinstance(payload["encoded"], str):
                return _error(422, 'a double-encoded request is {"encoded": "<JSON text>"} and nothing else')
            try:
                payload = self._loads(payload["encoded"])
            except Exception as e:  # noqa: BLE001
                return _error(400, f"the request's encoded field is not JSON ({type(e).__name__})")
        problem = request_problem(payload)
        if problem is not None:
            return _error(422, problem)
        try:
            reply = self._act(payload)
            text = self._dumps(reply)
            if double_encode:
                text = self._dumps(text)
        except Exception:  # noqa: BLE001  (deploy.py's contract: any failure in the model answers "error")
            log.error("the model failed on a request:\n%s", traceback.format_exc())
            return 200, _json("error")
        return 200, text.encode("utf-8")

    def handle(self, method: str, path: str, headers: Headers, body: bytes) -> Reply:
        """The whole request: `refuse`, then `answer`."""
        refused = self.refuse(method, path, headers)
        if refused is not None:
            return refused
        return self.answer(body)


def request_problem(payload: Any) -> Optional[str]:
    """What is wrong with a parsed request for deploy.py's `get_vla_action`, or None.

    Only the structure is checked here (the arrays' contents are the model's to judge): an object with
    `full_image`, `state` and a string `instruction`; `wrist_image` is optional, as in deploy.py (the model
    reads it when it was trained with a wrist camera, num_images_in_input > 1).
    """
    if not isinstance(payload, dict):
        return f"the request must be a JSON object with {', '.join(REQUIRED_KEYS)}, not {type(payload).__name__}"
    missing = [k for k in REQUIRED_KEYS if k not in payload]
    if missing:
        return f"the request lacks {', '.join(missing)} (deploy.py needs {', '.join(REQUIRED_KEYS)})"
    if not isinstance(payload["instruction"], str):
        return f"instruction must be a string, not {type(payload['instruction']).__name__}"
    for key in ("full_image", "state", "wrist_image"):
        if key in payload and (payload[key] is None or isinstance(payload[key], (str, bool, int, float))):
            return f"{key} must be an array, not {type(payload[key]).__name__}"
    return None
