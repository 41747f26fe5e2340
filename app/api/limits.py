"""A cap on the request body, enforced while it streams in.

A declared ``Content-Length`` over the cap is refused before a byte is read; a chunked or
lying body is cut off as soon as the bytes received pass the cap. Either way the client gets
the API's 413 error envelope, and the multipart parser (which spools files to an anonymous
temporary file) never holds more than the cap.
"""

from __future__ import annotations

from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.api.errors import error_body


class RequestTooLarge(HTTPException):
    def __init__(self, limit: int) -> None:
        super().__init__(
            status_code=413,
            detail=f"the request body is over the limit of {limit} bytes (MAX_UPLOAD_BYTES)",
        )


class BodySizeLimitMiddleware:
    def __init__(self, app: ASGIApp, max_body_size: int) -> None:
        self.app = app
        self.max_body_size = max_body_size

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.max_body_size
        declared = _content_length(scope)
        if declared is not None and declared > limit:
            from fastapi.responses import JSONResponse

            error = RequestTooLarge(limit)
            response = JSONResponse(
                error_body("payload_too_large", str(error.detail)),
                status_code=413,
                headers={"Connection": "close"},
            )
            await response(scope, receive, send)
            return
        received = 0

        async def limited_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    # Raised inside body parsing: FastAPI passes HTTPExceptions through to the
                    # app's handler, which answers with the error envelope.
                    raise RequestTooLarge(limit)
            return message

        await self.app(scope, limited_receive, send)


def _content_length(scope: Scope) -> int | None:
    for name, value in scope.get("headers", ()):
        if name == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None
    return None
