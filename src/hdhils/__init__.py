"""hdhils: the Japanese heavy-duty HEV HILS certification procedure (Kokujikan No. 281, 2007)."""

__version__ = "0.1.0"
