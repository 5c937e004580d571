#!/usr/bin/env python3
# Writes the hand-made seeds of fuzz_stream (tests/fuzz/fuzz_stream.cpp) into the folder given:
#   python3 tests/fuzz/stream_seeds.py tests/fuzz/corpus/stream
# FuzzedDataProvider takes integral values from the END of the input (the first byte read is the
# most significant) and byte strings from the front; the seeds use integral values only, so the
# encoder records each consumption in order and reverses the list. Keep it in step with the
# target's decoding (the op numbers and the order of the fields consumed).
import struct, sys, os

class Enc:
    def __init__(self): self.tail = []   # bytes consumed from the end, in consumption order
    def rng(self, lo, hi, v):
        # ConsumeIntegralInRange: range = hi-lo; reads bytes while offset < bits(range)
        r = hi - lo; v -= lo
        assert 0 <= v <= r
        n = 0
        while n < 8 and (r >> (8*n)) > 0: n += 1
        # result = lo + (acc % (r+1)); acc built as (acc << 8) | byte, bytes read from end
        bs = [(v >> (8*(n-1-i))) & 0xff for i in range(n)]
        self.tail += bs
    def u8(self, v): self.rng(0, 255, v)
    def b(self, v): self.rng(0, 1, 1 if v else 0)   # ConsumeBool = 1 & ConsumeIntegral<uint8>
    def u16(self, v): self.rng(0, 65535, v)
    def i16(self, v): self.rng(-32768, 32767, v)
    def data(self): return bytes(reversed(self.tail))

# ops: 0-4 sample, 5 wire servo, 6 wire move, 7 drive, 8 end, 9 gate torque toggle, 10-15 tick
def tick(e, k=0x01):  # k&7 != 0 → one period; k&0xC0 != 0xC0 → torque on
    e.rng(0, 15, 10); e.u8(k)

def sample(e, console, kind_interp, seq_case, seq_off, stamp_case, stamp_units, names_case,
           shape, values, n, perm=None):
    e.rng(0, 15, 0)
    e.rng(0, 2, console)
    e.rng(0, 3, 0 if kind_interp else 1)
    e.rng(0, 7, seq_case)
    if seq_case == 1: e.rng(0, 2, seq_off)
    elif seq_case != 0: e.rng(0, 2, seq_off)
    e.rng(0, 15, stamp_case)
    if stamp_case >= 3: e.rng(0, 300, stamp_units)
    e.rng(0, 15, 1)                   # received = now
    for j in range(n, 1, -1):         # the shuffle: identity
        e.rng(0, j - 1, (perm or {}).get(j, j - 1))
    e.rng(0, 15, names_case)
    e.u8(shape)
    for v in values:                  # shape&3 == 1 (at set point) or 2 (near hand): u16 in range
        e.u16(v)

def seed_servo_follow(n=2, setup=0x00):
    e = Enc(); e.u8(setup)
    for k in range(40):
        # near the hand (shape 2), positions-only, at the set point first
        sample(e, 0, False, 4, 0, 4, 0, 4, 0x01 if k == 0 else 0x02, [32768 + 600] * n if k else [32768]*n, n)
        tick(e); tick(e)
    for k in range(30): tick(e)       # silence: deadline
    return e.data()

def seed_interpolate(n=2, setup=0x04):
    e = Enc(); e.u8(setup)
    for k in range(30):
        sample(e, 0, True, 4, 0, 4, 0, 4, (0x01 if k == 0 else 0x02) | 0x08 | 0x10,
               [32768] * n if k == 0 else [33000] * n, n)
        for t in range(5): tick(e)
    e.rng(0, 15, 8); e.b(True)         # end: preempted
    for t in range(5): tick(e)
    return e.data()

def seed_two_consoles(n=2, setup=0x00):
    e = Enc(); e.u8(setup)
    for k in range(10):
        sample(e, 0, False, 4, 0, 4, 0, 4, 0x01, [32768] * n, n)
        sample(e, 1, False, 4, 0, 4, 0, 4, 0x01, [32768] * n, n)
        tick(e)
    e.rng(0, 15, 9)                    # the gate sees the torque off
    sample(e, 0, False, 4, 0, 4, 0, 4, 0x01, [32768] * n, n)
    e.rng(0, 15, 9)
    tick(e, 0xC1)                      # a tick with the torque off: held
    for k in range(5):
        sample(e, 1, False, 4, 0, 4, 0, 4, 0x01, [32768] * n, n); tick(e)
    return e.data()

def seed_bad_samples(n=2, setup=0x00):
    e = Enc(); e.u8(setup)
    for names_case in (0, 1, 2, 3):
        sample(e, 0, False, 4, 0, 4, 0, names_case, 0x01, [32768] * (n + (1 if names_case == 3 else 0) - (1 if names_case == 2 else 0)), n)
        if names_case == 0: pass
        tick(e)
    sample(e, 0, False, 4, 0, 1, 0, 4, 0x00, [], n)   # stale/lead stamp, raw values (fuzz_double)
    tick(e)
    return e.data()

def seed_drive_and_move(n=2, setup=0x00):
    e = Enc(); e.u8(setup)
    e.rng(0, 15, 7)
    for j in range(n): e.b(False); e.u16(50000)
    for t in range(20): tick(e)
    e.rng(0, 15, 7)
    for j in range(n): e.b(True)
    for t in range(20): tick(e)
    for goal in (45000, 2000):         # two wire moves: typical strings and lengths
        e.rng(0, 15, 6)
        e.rng(0, 7, 4); e.rng(0, 7, 4)  # arm_id, move_id typical
        e.rng(0, 15, 5); e.u8(1); e.rng(0, 31, 5)
        for j in range(n): e.rng(0, 7, 4)
        for j in range(n): e.u16(goal)
        e.rng(0, 15, 5); e.u8(1); e.rng(0, 31, 5)
        for j in range(n): e.u8(1); e.u16(32768)
        for t in range(3): tick(e)
    return e.data()

out = sys.argv[1]
os.makedirs(out, exist_ok=True)
seeds = {
    'servo-follow-then-deadline': seed_servo_follow(),
    'servo-follow-three-joints': seed_servo_follow(3, 0x01),
    'interpolate-then-preempted': seed_interpolate(),
    'interpolate-three-joints-ring4': seed_interpolate(3, 0x07),
    'two-consoles-torque-off': seed_two_consoles(),
    'bad-names-stale-raw': seed_bad_samples(),
    'drive-then-move': seed_drive_and_move(),
}
for name, d in seeds.items():
    open(os.path.join(out, name), 'wb').write(d)
    print(name, len(d))
