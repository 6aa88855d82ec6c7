"""What a replay writes: summary, report, AEM, replay.mcap, protobuf rows, plots, console series; imports shared, ccsds, prediction, analysis."""
