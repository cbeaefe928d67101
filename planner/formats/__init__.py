"""File formats operators already use: QGroundControl .plan, QGC WPL 110, KML, GeoJSON."""
