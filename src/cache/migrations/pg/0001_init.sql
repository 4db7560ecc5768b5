-- 0001 (PostgreSQL): the two caches of the seed's Algorithm 1, as in ../0001_init.sql.
-- Entries are keyed by the problem signature and the domain fingerprint, so an edited domain
-- never matches an old entry. Every row carries who approved it and when.
CREATE TABLE IF NOT EXISTS known_plans (
    signature       TEXT   NOT NULL,
    domain_fp       TEXT   NOT NULL,
    plan            TEXT   NOT NULL,                -- JSON array of steps "(action arg ...)"
    cost            BIGINT NOT NULL,
    source          TEXT   NOT NULL
        CHECK (source IN ('solver', 'llm-fixed', 'compiled', 'repaired')),
    review_feedback TEXT   NOT NULL DEFAULT '[]',   -- JSON array of review feedback
    model           TEXT,
    prompt_sha      TEXT,
    approved_by     TEXT   NOT NULL CHECK (length(trim(approved_by)) > 0),
    approved_at     TEXT   NOT NULL,
    PRIMARY KEY (signature, domain_fp)
);

CREATE TABLE IF NOT EXISTS known_flaws (
    signature   TEXT NOT NULL,
    domain_fp   TEXT NOT NULL,
    fixes       TEXT NOT NULL,                      -- JSON FixSet (src/pddl/patch.rs)
    rationale   TEXT NOT NULL,
    model       TEXT,
    prompt_sha  TEXT,
    approved_by TEXT NOT NULL CHECK (length(trim(approved_by)) > 0),
    approved_at TEXT NOT NULL,
    PRIMARY KEY (signature, domain_fp)
);
