"""Procedures of Kokujikan No. 281: operation check (Ch.1 §8), fuel economy (Ch.3), emissions
(Ch.4), HILS verification (Ch.5), and the statistics they share."""
