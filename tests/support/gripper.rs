//! Gripper as PDDL text, generated for any number of balls (shared by the test binaries that
//! need a task the optimal search cannot finish quickly).

/// Gripper with `balls` balls in room a, all wanted in room b: the optimal search's state space
/// grows exponentially with the balls, the satisficing planner's plan only linearly (3n - 1
/// steps are optimal).
pub fn pddl(balls: usize) -> (String, String) {
    let domain = "(define (domain gripper)
  (:requirements :strips)
  (:predicates (room ?r) (ball ?b) (gripper ?g) (at-robby ?r) (at ?b ?r) (free ?g)
               (carry ?o ?g))
  (:action move :parameters (?from ?to)
    :precondition (and (room ?from) (room ?to) (at-robby ?from))
    :effect (and (at-robby ?to) (not (at-robby ?from))))
  (:action pick :parameters (?obj ?room ?gripper)
    :precondition (and (ball ?obj) (room ?room) (gripper ?gripper) (at ?obj ?room)
                       (at-robby ?room) (free ?gripper))
    :effect (and (carry ?obj ?gripper) (not (at ?obj ?room)) (not (free ?gripper))))
  (:action drop :parameters (?obj ?room ?gripper)
    :precondition (and (ball ?obj) (room ?room) (gripper ?gripper) (carry ?obj ?gripper)
                       (at-robby ?room))
    :effect (and (at ?obj ?room) (free ?gripper) (not (carry ?obj ?gripper)))))
";
    let names: Vec<String> = (1..=balls).map(|i| format!("ball{i}")).collect();
    let mut init = String::from("(room rooma) (room roomb) (gripper left) (gripper right)");
    init.push_str(" (at-robby rooma) (free left) (free right)");
    for b in &names {
        init.push_str(&format!(" (ball {b}) (at {b} rooma)"));
    }
    let goal: String = names.iter().map(|b| format!(" (at {b} roomb)")).collect();
    let problem = format!(
        "(define (problem gripper-{balls}) (:domain gripper)
  (:objects rooma roomb left right {})
  (:init {init})
  (:goal (and{goal})))
",
        names.join(" ")
    );
    (domain.to_string(), problem)
}
