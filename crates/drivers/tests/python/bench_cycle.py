"""Benchmark worker for `benches/dynamixel_cycle.rs`: Bbot's control cycle with the official
ROBOTIS DynamixelSDK for Python, over the emulator's pseudo-terminal.

Usage: python bench_cycle.py PTY_PATH N_SERVOS

One cycle = GroupSyncWrite of Goal PWM (100, 2 bytes, parameters changed every cycle as a
control loop does) + GroupSyncRead.fastSyncRead of Present PWM, Current, Velocity, Position
(124, 12 bytes) + getData of velocity and position for every servo. Reads an iteration count
per line on stdin, runs that many cycles and prints the elapsed nanoseconds, the number of
failed cycles and the CPU nanoseconds of this thread (its own work and system calls) on stdout.
"""

import sys
import time

from dynamixel_sdk import COMM_SUCCESS, GroupSyncRead, GroupSyncWrite, PacketHandler, PortHandler

ADDR_GOAL_PWM = 100
ADDR_PRESENT = 124
ADDR_PRESENT_VELOCITY = 128
ADDR_PRESENT_POSITION = 132


def main(path, servos):
    ids = list(range(1, servos + 1))
    port = PortHandler(path)
    if not port.openPort() or not port.setBaudRate(4_000_000):
        sys.exit(f"cannot open {path}")
    packet = PacketHandler(2.0)
    write = GroupSyncWrite(port, packet, ADDR_GOAL_PWM, 2)
    read = GroupSyncRead(port, packet, ADDR_PRESENT, 12)
    for dxl_id in ids:
        write.addParam(dxl_id, [0, 0])
        read.addParam(dxl_id)
    print("ready", flush=True)
    for line in sys.stdin:
        iters = int(line)
        failures = 0
        start, cpu_start = time.perf_counter_ns(), time.thread_time_ns()
        for i in range(iters):
            goal = (i % 200) - 100
            for dxl_id in ids:
                write.changeParam(dxl_id, [goal & 0xFF, (goal >> 8) & 0xFF])
            if write.txPacket() != COMM_SUCCESS or read.fastSyncRead() != COMM_SUCCESS:
                failures += 1
                continue
            for dxl_id in ids:
                read.getData(dxl_id, ADDR_PRESENT_VELOCITY, 4)
                read.getData(dxl_id, ADDR_PRESENT_POSITION, 4)
        elapsed, cpu = time.perf_counter_ns() - start, time.thread_time_ns() - cpu_start
        print(elapsed, failures, cpu, flush=True)
    port.closePort()


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], int(sys.argv[2]))
