"""Rendezvous guidance: relative motion and propagation, impulse planning, primer vector, plan files, plan against flight, ``marmotte plan``; imports shared."""
