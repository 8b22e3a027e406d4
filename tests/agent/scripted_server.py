"""ScriptedChatServer: a scripted HTTP server speaking the OpenAI chat-completions wire format,
for FAULT INJECTION in tests only. It does not reason and is never used by the product: each
request gets the next scripted behaviour (a reply text, an HTTP status, a stall, a broken body).

    with ScriptedChatServer([reply('{"action": "env"}'), status(500), stall(30)]) as srv:
        OpenAIBackend(base_url=srv.base_url, model="scripted", ...)

Behaviours are tuples; a callable ``f(request_json) -> behaviour`` is evaluated per request.
When the script is used up, ``default`` applies (repeat the last behaviour by default).
"""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


def reply(text: str):
    return ("reply", text)


def status(code: int, body: str = '{"error": {"message": "scripted failure"}}'):
    return ("status", code, body)


def stall(seconds: float):
    return ("stall", seconds)


def broken_body():
    return ("broken",)


class ScriptedChatServer:
    def __init__(self, script=(), default=None, host: str = "127.0.0.1"):
        self.script = list(script)
        self.default = default
        self.requests: list[dict] = []
        self.headers: list[dict] = []
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._last = None
        srv = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *a):  # keep test output clean
                pass

            def _send(self, code: int, body: str, ctype: str = "application/json"):
                data = body.encode()
                try:
                    self.send_response(code)
                    self.send_header("Content-Type", ctype)
                    self.send_header("Content-Length", str(len(data)))
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):
                    pass

            def do_GET(self):
                if self.path.rstrip("/").endswith("/models"):
                    self._send(200, json.dumps({"object": "list", "data": [{"id": "scripted", "object": "model"}]}))
                else:
                    self._send(404, "{}")

            def do_POST(self):
                n = int(self.headers.get("Content-Length") or 0)
                raw = self.rfile.read(n) if n else b""
                try:
                    body = json.loads(raw or b"{}")
                except json.JSONDecodeError:
                    body = {}
                with srv._lock:
                    srv.requests.append(body)
                    srv.headers.append(dict(self.headers))
                    beh = srv._next(body)
                kind = beh[0]
                if kind == "stall":
                    srv._stop.wait(beh[1])
                    self._send(200, srv._completion('{"action": "abort", "reasoning": "late"}'))
                elif kind == "status":
                    self._send(beh[1], beh[2])
                elif kind == "broken":
                    self._send(200, "this is not json {", "application/json")
                else:
                    self._send(200, srv._completion(beh[1]))

        self._httpd = ThreadingHTTPServer((host, 0), Handler)
        self._httpd.daemon_threads = True
        self.port = self._httpd.server_address[1]
        self.base_url = f"http://{host}:{self.port}/v1"
        self._thread = threading.Thread(target=self._httpd.serve_forever, daemon=True)

    def _next(self, body):
        if self.script:
            beh = self.script.pop(0)
        elif self.default is not None:
            beh = self.default
        else:
            beh = self._last or reply("")
        self._last = beh
        if callable(beh):
            beh = beh(body)
        return beh

    @staticmethod
    def _completion(text: str) -> str:
        return json.dumps({
            "id": "scripted-1", "object": "chat.completion", "created": int(time.time()), "model": "scripted",
            "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
            "usage": {"prompt_tokens": 0, "completion_tokens": 0, "total_tokens": 0},
        })

    def start(self) -> "ScriptedChatServer":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._httpd.shutdown()
        self._httpd.server_close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
