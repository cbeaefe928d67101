<?xml version="1.0" encoding="UTF-8"?>
<!DOCTYPE mission [ <!ENTITY secret SYSTEM "file:///etc/passwd"> ]>
<mission name="&secret;">
  <home lat="43.46223" lon="1.27289" alt="185"/>
</mission>
