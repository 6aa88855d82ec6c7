"""The archive: ``marmotte archive`` over many passes and ``marmotte trend`` across them; imports shared, analysis, outputs."""
