"""Component models of the HEV models for approval (Kokujikan No. 281, Ch.1 §6), one module per
component, as pure functions compiled with numba so that the plant kernel calls them inline."""
