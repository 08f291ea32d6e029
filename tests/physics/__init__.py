"""Tests of kinema.physics (chapter 7): rigid bodies, joints, contacts, rag dolls, the demo."""
