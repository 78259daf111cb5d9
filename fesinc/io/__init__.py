"""File input and output: the JSON model format, its schema, atomic writes."""

from fesinc.io.atomic import atomic_write
from fesinc.io.jsonformat import dumps, load, loads, save
from fesinc.io.schema import schema

__all__ = ["atomic_write", "dumps", "load", "loads", "save", "schema"]
