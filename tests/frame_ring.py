"""The frame ring of the camera tests (the fixture ``frame_ring``, in tests/conftest.py)."""

#: The frames' size in these tests [px], and how many the ring holds.
W, H, CAPACITY = 64, 48, 64
