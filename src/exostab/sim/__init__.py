"""The MuJoCo side: reading the simulated sensors the way the hardware reports them."""
