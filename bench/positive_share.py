#!/usr/bin/env python3
"""Share of schema-valid request bodies the service accepts.

Reads the HAR file of a schemathesis run in positive mode (every body it sends is valid for
the spec) and prints, per operation and in total, how many bodies were answered 2xx (or 304)
and how many were refused with 422: the rules the spec does not state.

    python3 bench/positive_share.py target/contract/positive.har
"""
import collections
import json
import sys
import urllib.parse


def main(path: str) -> None:
    with open(path, encoding="utf-8") as har:
        entries = json.load(har)["log"]["entries"]
    counts = collections.defaultdict(collections.Counter)
    refusals = collections.Counter()
    for entry in entries:
        request, response = entry["request"], entry["response"]
        if request["method"] != "POST" or "postData" not in request:
            continue
        operation = "POST " + urllib.parse.urlsplit(request["url"]).path
        status = response["status"]
        kind = "accepted" if 200 <= status < 300 or status == 304 else str(status)
        counts[operation][kind] += 1
        if status == 422:
            try:
                body = json.loads(response["content"].get("text") or "{}")
            except json.JSONDecodeError:
                continue
            for error in body.get("errors", []):
                pointer = "/".join(
                    "N" if part.isdigit() else part for part in error["pointer"].split("/")
                )
                refusals[(operation, pointer, error["message"].split(",")[0][:60])] += 1
            if body.get("type", "").endswith("rank-deficient"):
                refusals[(operation, "", "rank deficient")] += 1
    total = collections.Counter()
    for operation in sorted(counts):
        tally = counts[operation]
        total.update(tally)
        sent = sum(tally.values())
        print(f"{operation:32} {sent:5} bodies, {tally['accepted']:5} accepted "
              f"({100 * tally['accepted'] / sent:5.1f} %), {dict(tally)}")
    sent = sum(total.values())
    if sent:
        print(f"{'total':32} {sent:5} bodies, {total['accepted']:5} accepted "
              f"({100 * total['accepted'] / sent:5.1f} %)")
    print(f"distinct refusal rules: {len({(op, p) for op, p, _ in refusals})}")
    for (operation, pointer, message), count in refusals.most_common(25):
        print(f"  {count:5} {operation} {pointer or '/'}: {message}")


if __name__ == "__main__":
    main(sys.argv[1])
