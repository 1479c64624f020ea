"""
Tests of handling.py (the policy server's request handling) with a stand-in model callable, stdlib only:

    python3 -m unittest discover -s tools/openvla_oft_server -p 'test_*.py'

No torch, numpy, fastapi or OpenVLA-OFT: the "model" is a function that records its calls; the arrays are
json_numpy-shaped dicts that stdlib json leaves as they are.
"""

import json
import logging
import os
import tempfile
import unittest
from pathlib import Path

from handling import SECRET_HEADER, Handler, SecretFileError, read_secret

SECRET = "s3cr3t-token_with.punctuation~"
ARRAY = {"__numpy__": "AAAA", "dtype": "|u1", "shape": [1, 1, 3]}
ACTIONS = [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]] * 8
# The refusals' warnings would clutter the test output (assertLogs still sees what is logged).
logging.getLogger("probeact.server").addHandler(logging.NullHandler())


def request(**overrides):
    body = {"full_image": ARRAY, "wrist_image": ARRAY, "state": ARRAY, "instruction": "pick up the bowl"}
    body.update(overrides)
    return json.dumps({k: v for k, v in body.items() if v is not ...}).encode()


class Model:
    """A stand-in for the model: records every observation it is given, answers a fixed chunk."""

    def __init__(self, fail=False):
        self.calls = []
        self.fail = fail

    def __call__(self, observation):
        self.calls.append(observation)
        if self.fail:
            raise RuntimeError("CUDA out of memory (stand-in) at /secret/path/model.py line 42")
        return ACTIONS


def post(handler, body, headers=None, path="/act", method="POST"):
    status, data = handler.handle(method, path, headers or {}, body)
    return status, json.loads(data)


class SecretTest(unittest.TestCase):
    def test_without_the_secret_is_refused_and_the_model_not_called(self):
        model = Model()
        status, body = post(Handler(model, secret=SECRET), request())
        self.assertEqual(status, 401)
        self.assertIn(SECRET_HEADER, body["error"])
        self.assertEqual(model.calls, [])

    def test_a_wrong_secret_is_refused(self):
        model = Model()
        handler = Handler(model, secret=SECRET)
        for wrong in ["nope", SECRET[:-1], SECRET + "x", "", SECRET.upper()]:
            status, body = post(handler, request(), {SECRET_HEADER: wrong})
            self.assertEqual(status, 401, wrong)
            self.assertNotIn(SECRET, json.dumps(body))
        # Sent twice (the right one and another): ambiguous, refused.
        pairs = [(SECRET_HEADER, SECRET), (SECRET_HEADER, "nope")]
        self.assertEqual(handler.handle("POST", "/act", pairs, request())[0], 401)
        self.assertEqual(model.calls, [])

    def test_an_unauthenticated_request_is_refused_before_anything_else(self):
        # A bad route, a bad method, a body that is not JSON: without the secret each is 401, nothing parsed.
        parsed = []

        def loads(b):
            parsed.append(b)
            return json.loads(b)

        model = Model()
        handler = Handler(model, secret=SECRET, loads=loads)
        self.assertEqual(post(handler, b"{not json", path="/docs", method="GET")[0], 401)
        self.assertEqual(post(handler, b"{not json")[0], 401)
        self.assertEqual((parsed, model.calls), ([], []))

    def test_the_right_secret_passes(self):
        model = Model()
        handler = Handler(model, secret=SECRET)
        # Header names are case-insensitive; surrounding whitespace of the value is not part of it.
        for name in [SECRET_HEADER, SECRET_HEADER.lower(), SECRET_HEADER.upper()]:
            status, body = post(handler, request(), {name: f" {SECRET} "})
            self.assertEqual(status, 200, name)
            self.assertEqual(body, ACTIONS)
        self.assertEqual(len(model.calls), 3)
        self.assertEqual(model.calls[0]["instruction"], "pick up the bowl")
        self.assertNotIn(SECRET, repr(handler))

    def test_no_secret_configured_lets_requests_pass(self):
        model = Model()
        handler = Handler(model)
        self.assertEqual(post(handler, request())[0], 200)
        self.assertEqual(post(handler, request(), {SECRET_HEADER: "anything"})[0], 200)
        self.assertEqual(len(model.calls), 2)
        with self.assertRaises(ValueError):
            Handler(model, secret="")


class RequestTest(unittest.TestCase):
    def setUp(self):
        self.model = Model()
        self.handler = Handler(self.model, secret=SECRET)
        self.auth = {SECRET_HEADER: SECRET}

    def post(self, body, **kw):
        return post(self.handler, body, self.auth, **kw)

    def test_malformed_requests_get_a_clear_4xx(self):
        cases = [
            (b"{not json", 400, "not JSON"),
            (b"[1, 2]", 422, "JSON object"),
            (request(full_image=...), 422, "lacks full_image"),
            (request(state=..., instruction=...), 422, "lacks state, instruction"),
            (request(instruction=7), 422, "instruction must be a string"),
            (request(full_image="a picture"), 422, "full_image must be an array"),
            (json.dumps({"encoded": "{}", "extra": 1}).encode(), 422, "double-encoded"),
            (json.dumps({"encoded": "{nope"}).encode(), 400, "encoded field is not JSON"),
        ]
        for body, status, words in cases:
            got, reply = self.post(body)
            self.assertEqual(got, status, body)
            self.assertIn(words, reply["error"], body)
        self.assertEqual(self.post(request(), path="/")[0], 404)
        self.assertEqual(self.post(request(), method="GET")[0], 405)
        self.assertEqual(self.model.calls, [])

    def test_wrist_image_is_optional_as_in_deploy_py(self):
        self.assertEqual(self.post(request(wrist_image=...)), (200, ACTIONS))

    def test_oversized_bodies_are_refused(self):
        handler = Handler(self.model, secret=SECRET, max_body_bytes=100)
        declared = {**self.auth, "Content-Length": "101"}
        self.assertEqual(handler.handle("POST", "/act", declared, b"")[0], 413)
        self.assertEqual(handler.handle("POST", "/act", self.auth, b" " * 101)[0], 413)
        self.assertEqual(self.model.calls, [])

    def test_a_model_failure_is_deploy_py_error_without_the_traceback(self):
        handler = Handler(Model(fail=True), secret=SECRET)
        with self.assertLogs("probeact.server", level="ERROR") as logged:
            status, data = handler.handle("POST", "/act", self.auth, request())
        self.assertEqual((status, data), (200, b'"error"'))
        # The traceback is in the server's log, not in the reply.
        self.assertIn("Traceback", "\n".join(logged.output))
        self.assertNotIn(b"CUDA", data)

    def test_double_encoded_requests_get_double_encoded_replies(self):
        inner = request().decode()
        status, reply = self.post(json.dumps({"encoded": inner}).encode())
        self.assertEqual(status, 200)
        self.assertEqual(json.loads(reply), ACTIONS)


class SecretFileTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.addCleanup(self.dir.cleanup)

    def write(self, name, content: bytes) -> Path:
        path = Path(self.dir.name) / name
        path.write_bytes(content)
        return path

    def test_the_contents_stripped_of_surrounding_whitespace(self):
        self.assertEqual(read_secret(self.write("ok", f"  {SECRET}\n\n".encode())), SECRET)

    def test_reading_errors_name_the_file(self):
        missing = Path(self.dir.name) / "absent"
        cases = [
            (missing, "cannot read"),
            (self.write("empty", b""), "is empty"),
            (self.write("blank", b" \n\t\n"), "is empty"),
            (self.write("binary", b"\xff\xfe"), "non-ASCII"),
            (self.write("two-lines", b"abc\ndef\n"), "control characters"),
            (Path(self.dir.name), "cannot read"),
        ]
        for path, words in cases:
            with self.assertRaises(SecretFileError) as caught:
                read_secret(path)
            message = str(caught.exception)
            self.assertIn(str(path), message)
            self.assertIn(words, message)
        # The message names the file, never its contents.
        with self.assertRaises(SecretFileError) as caught:
            read_secret(self.write("two", b"hunter2\nhunter3"))
        self.assertNotIn("hunter", str(caught.exception).replace(self.dir.name, ""))

    @unittest.skipIf(os.name != "posix" or os.geteuid() == 0, "root reads any file")
    def test_an_unreadable_file_names_the_file(self):
        path = self.write("locked", SECRET.encode())
        path.chmod(0)
        with self.assertRaises(SecretFileError) as caught:
            read_secret(path)
        self.assertIn(str(path), str(caught.exception))


if __name__ == "__main__":
    unittest.main()
