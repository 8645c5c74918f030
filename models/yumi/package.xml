<?xml version="1.0"?>
<package format="2">
  <name>foon_drake_yumi</name>
  <version>0.1.0</version>
  <description>ABB YuMi IRB 14000 with servo grippers, authored for foon-drake from kinematic facts (models/yumi/generate.py).</description>
  <maintainer email="foon-drake@example.invalid">foon-drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
