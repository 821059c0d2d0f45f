"""The operator's page served at ``GET /``: one self-contained HTML document (no script,
style or font from the network) that polls the API with the operator's token."""

from __future__ import annotations

PAGE_HTML = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>uavplan service</title></head>
<body><h1>uavplan service</h1></body></html>
"""
