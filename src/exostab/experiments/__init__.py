"""The paper's analyses and experiments (impact angle, component rigs, walking)."""
