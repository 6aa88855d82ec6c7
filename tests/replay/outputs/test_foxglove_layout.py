"""``foxglove-layout.json`` names only channels of ``replay.mcap``, and every panel Foxglove needs."""

from __future__ import annotations

import json

from ingest.mcap_reader import McapReader
from replay.outputs.foxglove_layout import foxglove_layout, named_topics


def test_every_topic_the_layout_names_is_a_channel_of_the_replay(planted):
    _, _, written = planted
    layout = json.loads(written['layout'].read_text())
    with McapReader(written['mcap']) as r:
        channels = {c.topic for c in r.channels.values()}
    named = named_topics(layout)
    assert named <= channels, named - channels
    assert {'/gyro_bias', '/events', '/attitude/error/truth', '/attitude/reconstructed'} <= named

    # the split tree holds exactly the configured panels
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node['first']) + leaves(node['second'])

    assert sorted(leaves(layout['layout'])) == sorted(layout['configById'])


def test_a_pass_without_truth_gets_no_truth_plot():
    layout = foxglove_layout(['/attitude/reconstructed', '/gyro_bias', '/residuals/mag'])
    assert 'Plot!error_truth' not in layout['configById']
    assert named_topics(layout) == {'/attitude/reconstructed', '/gyro_bias', '/residuals/mag'}
