<?xml version="1.0"?>
<mission name="minimal">
  <home lat="43.4" lon="1.2" alt="185"/> <!-- Muret aérodrome -->
</mission>
