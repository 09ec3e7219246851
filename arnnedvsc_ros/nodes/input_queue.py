"""How the controller reads its inputs: KEEP_ALL, deep (every message is taken and counted,
or reported lost), and the newest already queued taken on demand (real time answers only the
newest state)."""

from __future__ import annotations

from rclpy.qos import HistoryPolicy, QoSProfile

# The inputs are read KEEP_ALL (a reliable reader then never overwrites a message unseen:
# Fast DDS reports a writer's drops as lost messages, but not a KEEP_LAST reader's own
# overwrites), so a flood is either taken and counted here or counted as lost. Real time
# still answers only the newest state (the rest are skipped or dropped, each counted);
# lock-step has one state in flight. Measured with 10,000 forged states: counted + lost =
# 10,070 (the surplus: the plant's own states the flood pushed out).
INPUT_DEPTH = 1000


def deeper(qos: QoSProfile) -> QoSProfile:
    """``qos`` read KEEP_ALL (see INPUT_DEPTH); it matches the same writers."""
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=INPUT_DEPTH,
                      reliability=qos.reliability, durability=qos.durability)


def take_newest(sub):
    """One more message already queued on ``sub`` (None if there is none)."""
    try:
        with sub.handle:
            got = sub.handle.take_message(sub.msg_type, sub.raw)
    except Exception:
        return None
    return None if got is None else got[0]
