#!/usr/bin/env python3
"""N raw WebSocket clients of a torquelab-viewer that read every frame and render nothing: the
server's side of "3 browsers open" without the browsers' own (software-rendering) CPU.
Prints the frames each received per second.   ws_clients.py HOST:PORT N SECONDS
"""
import socket
import sys
import threading
import time

hostport, n, secs = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
host, port = hostport.rsplit(":", 1)
counts = [0] * n


def client(i):
    s = socket.create_connection((host, int(port)))
    s.sendall(b"GET /ws HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
              b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n")
    buf = b""
    while b"\r\n\r\n" not in buf:
        buf += s.recv(4096)
    buf = buf.split(b"\r\n\r\n", 1)[1]
    s.settimeout(0.5)
    end = time.time() + secs
    while time.time() < end:
        try:
            chunk = s.recv(65536)
        except socket.timeout:
            continue
        if not chunk:
            break
        buf += chunk
        while len(buf) >= 2:  # RFC 6455 §5.2, server frames are unmasked
            ln, hdr = buf[1] & 0x7F, 2
            if ln == 126:
                if len(buf) < 4:
                    break
                ln, hdr = int.from_bytes(buf[2:4], "big"), 4
            elif ln == 127:
                if len(buf) < 10:
                    break
                ln, hdr = int.from_bytes(buf[2:10], "big"), 10
            if len(buf) < hdr + ln:
                break
            if buf[0] & 0x0F == 1:
                counts[i] += 1
            buf = buf[hdr + ln:]
    s.close()


threads = [threading.Thread(target=client, args=(i,)) for i in range(n)]
for t in threads:
    t.start()
for t in threads:
    t.join()
print("raw clients: frames received per second, per client: " + ", ".join(f"{c / secs:.1f}" for c in counts))
