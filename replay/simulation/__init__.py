"""Simulated passes: the leo, hipparcos and rendezvous scenarios, their mission files and the pass writer; imports shared, ccsds, prediction, guidance."""
