"""The plant's own counters as a bag recorded them (``/diagnostics``, its last status)."""

from __future__ import annotations

from pathlib import Path

from arnnedvsc_ros import topics


def plant_status(path: str | Path, namespace: str = "", node: str = "plant_simulator"
                 ) -> dict[str, str]:
    """Key -> value of the newest status of ``node`` in the bag's /diagnostics ({} if none).

    The plant publishes its totals when it finishes, so in a complete recording this is the
    run's final count (the same one ``arnnedvsc run`` prints)."""
    from arnnedvsc_ros.bag.errors import BagError
    from arnnedvsc_ros.bag.reader import bag_info, open_bag

    topic = "/" + topics.DIAGNOSTICS.strip("/")
    name = f"{namespace.rstrip('/')}/{node}"
    try:
        if topic not in {t.name for t in bag_info(path).topics}:
            return {}
        last: dict[str, str] = {}
        with open_bag(path) as bag:
            for _topic, _type, _ns, msg in bag.messages([topic]):
                for st in msg.status:
                    if st.name == name:
                        last = {kv.key: kv.value for kv in st.values}
        return last
    except BagError:
        return {}
