"""Operator feedback from other front ends (a GUI, a speech recognizer, a test) over a local socket.

Clients connect to host:port and send events as JSON lines (lerobot_orpa.devices.events); each is
applied at the next control step after it arrives. A malformed line is logged and skipped; a server
that dies is a device failure (poll answers `none`, the robot goes on with plain ACT).
"""

from __future__ import annotations

import json
import logging
import queue
import socket
import threading
import time

from .device import FeedbackDevice, FeedbackDeviceError
from .events import FeedbackEvent, parse_event

logger = logging.getLogger(__name__)


class SocketFeedbackDevice(FeedbackDevice):
    def __init__(self, host: str = "127.0.0.1", port: int = 5557, **kwargs):
        super().__init__(**kwargs)
        self.host, self.port = host, port
        self._queue: queue.Queue[tuple[float, FeedbackEvent]] = queue.Queue()
        self._server: socket.socket | None = None
        self._error: Exception | None = None

    def connect(self) -> None:
        self._server = socket.create_server((self.host, self.port))
        self.port = self._server.getsockname()[1]
        threading.Thread(target=self._serve, daemon=True).start()
        logger.info("operator feedback: listening for JSON-lines events on %s:%d", self.host, self.port)

    def _serve(self) -> None:
        try:
            while True:
                conn, _ = self._server.accept()
                threading.Thread(target=self._read, args=(conn,), daemon=True).start()
        except OSError as e:
            if self._server is not None:  # not a shutdown
                self._error = e

    def _read(self, conn: socket.socket) -> None:
        with conn, conn.makefile("r", encoding="utf-8") as lines:
            for n, line in enumerate(lines, 1):
                if not line.strip():
                    continue
                try:
                    event = parse_event(json.loads(line), f"socket line {n}", self.keys.steps_cfg)
                    self._queue.put((time.perf_counter(), event))
                except (ValueError, json.JSONDecodeError) as e:
                    logger.warning("operator feedback: skipped a bad socket event: %s", e)

    def _update(self, step: int) -> None:
        if self._error is not None:
            raise FeedbackDeviceError(f"socket server on port {self.port} died: {self._error}")
        while True:
            try:
                received_at, event = self._queue.get_nowait()
            except queue.Empty:
                return
            if event.key is not None:
                self.press(event.key)
            else:
                self.give(event.feedback)
            self.changed_at = received_at  # latency counts from arrival, not from this poll

    def disconnect(self) -> None:
        server, self._server = self._server, None
        if server is not None:
            server.close()
