#!/usr/bin/env python3
"""A ROS program written for KnowRob's json_prolog, run unchanged against artprof-ros.

The client classes below have the shape of KnowRob's ``json_prolog`` Python client
(``Prolog(name_space, timeout, wait_for_services)`` with ``query`` / ``once`` /
``all_solutions``, ``PrologQuery.solutions()`` / ``finish()``, ``PrologException``); they
import nothing but rospy and ``json_prolog_msgs``. Point ``PYTHONPATH`` at the generated
messages (``python -m artprof_bridge.ros.messages`` prints the folder) and run::

    PYTHONPATH=$(python -m artprof_bridge.ros.messages) python knowrob_json_prolog.py

With ``--namespace rosprolog`` it uses KnowRob's later rosprolog service names.
"""

import argparse
import json

import rospy
from json_prolog_msgs import srv


class PrologException(Exception):
    pass


class PrologQuery(object):
    def __init__(
        self,
        query_str,
        iterative=True,
        simple_query_srv=None,
        next_solution_srv=None,
        finish_srv=None,
    ):
        self._simple_query_srv = simple_query_srv
        self._next_solution_srv = next_solution_srv
        self._finish_query_srv = finish_srv
        self._finished = False
        self._query_id = None
        result = self._simple_query_srv(id=self.get_id(), query=query_str, mode=iterative)
        if not result.ok:
            self._finished = True
            raise PrologException("Prolog query failed: {}".format(result.message))

    def solutions(self):
        try:
            while not self._finished:
                next_solution = self._next_solution_srv(id=self.get_id())
                if next_solution.status == srv.PrologNextSolutionResponse.OK:
                    yield json.loads(next_solution.solution)
                elif next_solution.status == srv.PrologNextSolutionResponse.WRONG_ID:
                    raise PrologException(
                        "Query id {} invalid. Maybe another process terminated our query?".format(
                            self.get_id()
                        )
                    )
                elif next_solution.status == srv.PrologNextSolutionResponse.QUERY_FAILED:
                    raise PrologException("Prolog query failed: {}".format(next_solution.solution))
                elif next_solution.status == srv.PrologNextSolutionResponse.NO_SOLUTION:
                    break
                else:
                    raise PrologException("Unknown query status {}".format(next_solution.status))
        finally:
            self.finish()

    def finish(self):
        if not self._finished:
            try:
                self._finish_query_srv(id=self.get_id())
            finally:
                self._finished = True

    def get_id(self):
        if self._query_id is None:
            self._query_id = "PYTHON_QUERY_{}".format(rospy.Time.now().to_nsec())
        return self._query_id


class Prolog(object):
    def __init__(self, name_space="json_prolog", timeout=None, wait_for_services=True):
        query_name = "simple_query" if name_space.strip("/") == "json_prolog" else "query"
        self._simple_query_srv = rospy.ServiceProxy(
            "{}/{}".format(name_space, query_name), srv.PrologQuery
        )
        self._next_solution_srv = rospy.ServiceProxy(
            "{}/next_solution".format(name_space), srv.PrologNextSolution
        )
        self._finish_query_srv = rospy.ServiceProxy(
            "{}/finish".format(name_space), srv.PrologFinish
        )
        if wait_for_services:
            rospy.loginfo("waiting for {} services".format(name_space))
            self._simple_query_srv.wait_for_service(timeout=timeout)
            self._next_solution_srv.wait_for_service(timeout=timeout)
            self._finish_query_srv.wait_for_service(timeout=timeout)
            rospy.loginfo("{} services ready".format(name_space))

    def query(self, query_str):
        return PrologQuery(
            query_str,
            simple_query_srv=self._simple_query_srv,
            next_solution_srv=self._next_solution_srv,
            finish_srv=self._finish_query_srv,
        )

    def once(self, query_str):
        q = None
        try:
            q = PrologQuery(
                query_str,
                simple_query_srv=self._simple_query_srv,
                next_solution_srv=self._next_solution_srv,
                finish_srv=self._finish_query_srv,
            )
            return next(q.solutions())
        except StopIteration:
            return []
        finally:
            if q:
                q.finish()

    def all_solutions(self, query_str):
        q = PrologQuery(
            query_str,
            iterative=False,
            simple_query_srv=self._simple_query_srv,
            next_solution_srv=self._next_solution_srv,
            finish_srv=self._finish_query_srv,
        )
        return list(q.solutions())


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--namespace", default="json_prolog")
    args = parser.parse_args(rospy.myargv()[1:])
    rospy.init_node("test_json_prolog", anonymous=True)
    prolog = Prolog(name_space=args.namespace, timeout=30)
    # KnowRob's own example query, iterated one solution at a time.
    query = prolog.query("member(A, [1, 2, 3, 4]), B = ['x', A]")
    for solution in query.solutions():
        print("Found solution. A = %s, B = %s" % (solution["A"], solution["B"]))
    query.finish()
    print("once: %s" % json.dumps(prolog.once("rdfs_subclass_of(artprof:'Apple', X)")))
    fruit = prolog.all_solutions("rdfs_subclass_of(X, artprof:'Fruit')")
    print("all_solutions: %d subclasses of Fruit" % len(fruit))
    try:
        prolog.query("member(X, [1, 2")
    except PrologException as e:
        print("refused: %s" % e)
