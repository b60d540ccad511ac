"""Nominal gait generation (Hybrid Zero Dynamics): floating-base dynamics, contact, impact."""
