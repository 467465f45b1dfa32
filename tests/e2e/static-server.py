"""The e2e suite's plain static file server for the widget pages, served as a host page
would be: Python's http.server, no dev-server transforms, plus the two headers that make a
page cross-origin isolated (the CPU engine then runs onnxruntime-web with threads; README
"Threads"). 'require-corp', the strict one of the two policies the README names (the vite
dev server sends 'credentialless'), so the widget is tested under both.

    python3 tests/e2e/static-server.py PORT
"""

import http.server
import sys


class IsolatedHandler(http.server.SimpleHTTPRequestHandler):
    def end_headers(self) -> None:
        self.send_header("Cross-Origin-Opener-Policy", "same-origin")
        self.send_header("Cross-Origin-Embedder-Policy", "require-corp")
        super().end_headers()

    def log_message(self, format: str, *args: object) -> None:  # noqa: A002 (the base class's name)
        pass


if __name__ == "__main__":
    port = int(sys.argv[1])
    http.server.ThreadingHTTPServer(("127.0.0.1", port), IsolatedHandler).serve_forever()
