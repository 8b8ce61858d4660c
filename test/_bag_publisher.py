"""
Helper process for the recorder tests: publish numbered std_msgs/String on /numbers.

Usage: python _bag_publisher.py RATE_HZ COUNT [DEPTH] (the publisher's history, 1000 by
default). Prints the number published so far
after every 50th message and the last, so the test knows how many went out before it
acted (at most 49 more than printed) without filling a pipe nobody reads yet.
"""

import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from std_msgs.msg import String


def main():
    rate, count = float(sys.argv[1]), int(sys.argv[2])
    depth = int(sys.argv[3]) if len(sys.argv) > 3 else 1000
    rclpy.init()
    node = rclpy.create_node("numbers_publisher")
    publisher = node.create_publisher(String, "/numbers", depth)
    try:
        # Wait for the recorder to match, so the first message is not lost to discovery.
        deadline = time.monotonic() + 20.0
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        start = time.monotonic()
        for k in range(count):
            publisher.publish(String(data=str(k)))
            if (k + 1) % 50 == 0 or k + 1 == count:
                print(k + 1, flush=True)
            time.sleep(max(0.0, start + (k + 1) / rate - time.monotonic()))
        time.sleep(0.5)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
