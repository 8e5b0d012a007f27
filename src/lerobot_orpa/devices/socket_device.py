"""Operator feedback from other front ends (a GUI, a speech recognizer, a test) over a local socket.

Clients connect to host:port and send events as JSON lines (lerobot_orpa.devices.events); each is
applied at the next control step after it arrives, one utterance a step (a `text` sentence, from a speech
recognizer say, is parsed as its line is read). A bad line (not UTF-8, not JSON, a refused event) is logged
with the client's address and line number and skipped, and the connection reads on; a server that dies is a
device failure (poll answers `none`, the robot goes on with plain ACT).
"""

from __future__ import annotations

import logging
import queue
import socket
import threading
import time

from .device import FeedbackDevice, FeedbackDeviceError
from .events import EventError, FeedbackEvent, parse_line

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
                conn, address = self._server.accept()
                peer = f"{address[0]}:{address[1]}"
                threading.Thread(target=self._read, args=(conn, peer), daemon=True).start()
        except Exception as e:
            if self._server is not None:  # not a shutdown
                self._error = e

    def _read(self, conn: socket.socket, peer: str) -> None:
        """One client's lines, in binary and decoded one by one, so no bytes can stop the reading."""
        try:
            with conn, conn.makefile("rb") as lines:
                for n, line in enumerate(lines, 1):
                    try:
                        event = parse_line(line, f"{peer} line {n}", self.keys.steps_cfg)
                    except EventError as e:
                        logger.warning("operator feedback: skipped a bad socket event: %s", e)
                        continue
                    except Exception:
                        logger.exception("operator feedback: skipped %s line %d, which could not be read", peer, n)
                        continue
                    if event is not None:
                        self._queue.put((time.perf_counter(), event))
        except OSError as e:
            logger.warning("operator feedback: lost the connection from %s (%s)", peer, e)
        except Exception:
            logger.exception("operator feedback: stopped reading %s; its later events are lost", peer)

    def _update(self, step: int) -> None:
        if self._error is not None:
            raise FeedbackDeviceError(f"socket server on port {self.port} died: {self._error}")
        while True:
            try:
                received_at, event = self._queue.get_nowait()
            except queue.Empty:
                return
            self.apply(event, received_at)  # latency counts from arrival, not from this poll

    def disconnect(self) -> None:
        server, self._server = self._server, None
        if server is not None:
            server.close()
