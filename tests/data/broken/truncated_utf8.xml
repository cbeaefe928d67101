<?xml version="1.0" encoding="UTF-8"?>
<mission name="déjà">
  <home lat="43.46223" lon="1.27289" alt="185"/>
  <�