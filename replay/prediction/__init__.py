"""Predicted attitude: the provider interface, attitude laws, dynamics, the free rigid body, Bois's theory and their compiled kernels; imports ccsds."""
