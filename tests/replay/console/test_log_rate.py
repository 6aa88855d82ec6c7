"""A flood of one SDK warning becomes a few lines and a count (2,000 in 0.03 s before)."""

import io
import logging

from replay.console.log_rate import RateLimit


def test_a_flood_is_cut_to_the_burst_and_counted():
    stream = io.StringIO()
    handler = logging.StreamHandler(stream)
    limit = RateLimit(burst=5, window_s=0.2)
    handler.addFilter(limit)
    logger = logging.getLogger('foxglove.websocket.test')
    logger.addHandler(handler)
    logger.propagate = False
    try:
        for _ in range(2000):
            logger.warning('invalid frame from client')
        assert stream.getvalue().count('\n') == 5 and limit.suppressed == 1995
        import time

        time.sleep(0.25)
        logger.warning('invalid frame from client')
        last = stream.getvalue().splitlines()[-1]
        assert '1995 similar messages suppressed' in last
        logging.getLogger('foxglove.other').addHandler(handler)
        logging.getLogger('foxglove.other').propagate = False
        logging.getLogger('foxglove.other').warning('another logger, its own budget')
        assert stream.getvalue().splitlines()[-1] == 'another logger, its own budget'
    finally:
        logger.removeHandler(handler)
        logging.getLogger('foxglove.other').removeHandler(handler)
