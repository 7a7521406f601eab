"""A client for halfwayd, the halfway render daemon (docs/protocol.md is the wire contract).

    from halfway_client import Client, HalfwayError

    client = Client("http://127.0.0.1:8080")
    image = client.render({"objects": [{"mesh": {"sphere": {}}}]})
    open("sphere.png", "wb").write(image)
    print(image.server_timing, image.halfway_error, image.etag)

Standard library only. One Client holds one keep-alive connection: give each thread its own.
"""

from .client import (
    Client,
    HalfwayError,
    Job,
    PredictedError,
    RenderResult,
    Scene,
    media_type_for,
    parse_halfway_error,
    parse_server_timing,
)

__all__ = [
    "Client",
    "HalfwayError",
    "Job",
    "PredictedError",
    "RenderResult",
    "Scene",
    "media_type_for",
    "parse_halfway_error",
    "parse_server_timing",
]

__version__ = "0.1.0"
