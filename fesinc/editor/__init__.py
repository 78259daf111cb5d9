"""The interactive editor: ``fesinc edit FILE``, a local web page over an editing session.

:func:`fesinc.editor.server.create_app` builds the Starlette application (JSON API,
token and Host/Origin checks, recovery file); :mod:`fesinc.editor.cli` adds the
``edit`` command. The page itself is plain HTML/JS/SVG in ``static/``.
"""

from fesinc.editor.server import Editor, create_app, recovery_path

__all__ = ["Editor", "create_app", "recovery_path"]
